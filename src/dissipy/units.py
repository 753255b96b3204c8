"""Unit systems: reduced (default), and LAMMPS ``real`` and ``metal``, converted at I/O only.

Kernels never see units. A unit system fixes what the numbers in the input file and in the
outputs mean; :class:`UnitSystem` converts them once, when the input is built into API
objects and when outputs are written (with :mod:`pint`, using its CODATA constants).

Internal units (what the state arrays hold) are consistent with ``F = m a`` and ``k_B = 1``:

* ``reduced``: everything as given (``k_B = 1``; temperatures are energies).
* ``real`` and ``metal``: length, mass and energy are the user's (Å, g/mol, kcal/mol or eV,
  per particle); the internal time unit is ``tau = sqrt(m Å^2 / E)`` (48.888 fs in real,
  0.010181 ps in metal); internal temperature is the energy ``k_B T``.

So lengths, masses, energies and forces need no conversion in ``real``/``metal``; times,
temperatures, velocities, frictions and pressures do.

Dimensions are written as products of powers of the base dimensions ``length``, ``mass``,
``energy``, ``time``, ``temperature`` (e.g. ``"energy/length^2"``, ``"mass/time"``,
``"1/length^3"``, ``"1"``), or with the names ``velocity``, ``force``, ``pressure``,
``momentum``. ``pressure`` and ``mass/length^3`` have their own LAMMPS units (atm or bar,
g/cm^3) rather than the composed ones.
"""

import functools
import re

from .errors import InputError

BASE = ("length", "mass", "energy", "time", "temperature")

#: named dimensions -> their composition
ALIASES = {
    "velocity": "length/time",
    "force": "energy/length",
    "pressure": "energy/length^3",
    "momentum": "mass*length/time",
}

#: user units of each system, in pint syntax, with short labels for headers
SYSTEMS = {
    "reduced": None,
    "real": {
        "length": ("angstrom", "angstrom"),
        "mass": ("gram/mole", "g/mol"),
        "energy": ("kilocalorie/mole", "kcal/mol"),
        "time": ("femtosecond", "fs"),
        "temperature": ("kelvin", "K"),
        "pressure": ("atmosphere", "atm"),
        "mass/length^3": ("gram/centimeter^3", "g/cm^3"),
    },
    "metal": {
        "length": ("angstrom", "angstrom"),
        "mass": ("gram/mole", "g/mol"),
        "energy": ("electron_volt", "eV"),
        "time": ("picosecond", "ps"),
        "temperature": ("kelvin", "K"),
        "pressure": ("bar", "bar"),
        "mass/length^3": ("gram/centimeter^3", "g/cm^3"),
    },
}

#: labels of reduced units (sigma, m, epsilon: the length, mass and energy scales)
REDUCED_LABELS = {"length": "sigma", "mass": "m", "energy": "epsilon", "time": "tau",
                  "temperature": "epsilon/k_B"}

_TERM = re.compile(r"^([a-z_]+)(?:\^(-?\d+))?$")


@functools.lru_cache(maxsize=None)
def parse_dimension(dim: str) -> tuple:
    """Exponents of ``(length, mass, energy, time, temperature)`` for ``dim``.

    >>> parse_dimension("energy/length^2")
    (-2, 0, 1, 0, 0)
    """
    dim = ALIASES.get(dim, dim).replace(" ", "")
    exps = dict.fromkeys(BASE, 0)
    if dim in ("1", ""):
        return tuple(exps.values())
    num, *dens = dim.split("/")
    for sign, group in [(1, num)] + [(-1, d) for d in dens]:
        for term in group.split("*"):
            if term == "1":
                continue
            m = _TERM.match(term)
            if not m or (m.group(1) not in BASE and m.group(1) not in ALIASES):
                raise InputError(f"unknown dimension {dim!r}: use products of powers of "
                                 f"{', '.join(BASE)} (e.g. 'energy/length^2')")
            power = sign * int(m.group(2) or 1)
            sub = (parse_dimension(m.group(1)) if m.group(1) in ALIASES
                   else tuple(int(b == m.group(1)) for b in BASE))
            for b, e in zip(BASE, sub):
                exps[b] += power * e
    return tuple(exps.values())


def _compose_label(exps: tuple, labels: dict) -> str:
    num = [labels[b] + (f"^{e}" if e != 1 else "") for b, e in zip(BASE, exps) if e > 0]
    den = [labels[b] + (f"^{-e}" if e != -1 else "") for b, e in zip(BASE, exps) if e < 0]
    text = "*".join(num) or "1"
    for d in den:
        text += "/" + d
    return text


class UnitSystem:
    """Conversion between a unit system's numbers and dissipy's internal numbers.

    Parameters
    ----------
    name : {"reduced", "real", "metal"}
    """

    def __init__(self, name: str = "reduced"):
        if name not in SYSTEMS:
            raise InputError(f"units = {name!r}: must be one of {', '.join(map(repr, SYSTEMS))}")
        self.name = name
        self._spec = SYSTEMS[name]
        self._cache: dict[str, float] = {}

    @property
    def reduced(self) -> bool:
        """Whether this is the reduced system (every factor is 1)."""
        return self._spec is None

    def factor(self, dim: str) -> float:
        """Multiplier taking a value of dimension ``dim`` from user to internal units."""
        if self.reduced or dim in ("1", ""):
            return 1.0
        if dim not in self._cache:
            self._cache[dim] = _pint_factor(self.name, dim)
        return self._cache[dim]

    def to_internal(self, value, dim: str):
        """``value`` (a number or array, user units) in internal units."""
        f = self.factor(dim)
        return value if f == 1.0 else value * f

    def from_internal(self, value, dim: str):
        """``value`` (internal units) in user units."""
        f = self.factor(dim)
        return value if f == 1.0 else value / f

    def label(self, dim: str) -> str:
        """Short unit label for headers, e.g. ``"kcal/mol/angstrom"`` or ``"epsilon/sigma"``."""
        if dim in ("1", ""):
            return "1"
        if self.reduced:
            return _compose_label(parse_dimension(dim), REDUCED_LABELS)
        special = _special(self._spec, dim)
        if special is not None:
            return special[1]
        return _compose_label(parse_dimension(dim), {b: self._spec[b][1] for b in BASE})

    def describe(self) -> dict:
        """Plain-data record of the system (written into every output)."""
        dims = BASE + ("velocity", "force", "pressure")
        return {"system": self.name, **{d: self.label(d) for d in dims},
                "k_B": 1.0 if self.reduced else self.factor("temperature")}


def _special(spec: dict, dim: str, base: bool = True):
    """The system's own unit of ``dim`` (a base dimension, pressure, mass density), if any."""
    for key in (dim, ALIASES.get(dim, dim)):
        if key in spec and (base or key not in BASE):
            return spec[key]
    exps = parse_dimension(dim)
    for key, entry in spec.items():
        if key not in BASE and parse_dimension(key) == exps:
            return entry
    return None


def _pint_factor(system: str, dim: str) -> float:
    """The factor of ``dim`` in ``system``: the system's own unit of ``dim`` if it has one
    (pressure, mass density), else the product of the base dimensions' factors to their
    powers, in the order of :data:`BASE` (plain float arithmetic)."""
    factors = _system_factors(system)
    key = _special_key(SYSTEMS[system], dim)
    if key is not None:
        return factors[key]
    f = 1.0
    for b, e in zip(BASE, parse_dimension(dim)):
        if e:
            f *= factors[b] ** e
    return f


def _special_key(spec: dict, dim: str):
    """The key of the system's own (non-base) unit of ``dim`` in ``spec``, or None."""
    for key in (dim, ALIASES.get(dim, dim)):
        if key in spec and key not in BASE:
            return key
    exps = parse_dimension(dim)
    for key in spec:
        if key not in BASE and parse_dimension(key) == exps:
            return key
    return None


@functools.lru_cache(maxsize=None)
def _system_factors(system: str) -> dict:
    """Every factor of ``system`` (its base dimensions and its own units), computed together,
    once per process, on a registry of their own in a fixed order.

    pint's results depend in the last bit on what its registry converted before (its caches
    of root units): computed one at a time, when first asked for, a factor would depend on
    the order in which a run asks for them, and a run resumed from a checkpoint (which
    builds its objects in another order than a fresh start) would not continue bit for bit.
    """
    import pint  # lazy: pint takes ~0.4 s to import; only physical unit systems need it

    ureg = pint.UnitRegistry()
    Q = ureg.Quantity
    spec = SYSTEMS[system]
    avogadro = Q(1.0, "avogadro_constant")

    def per_particle(q):  # g/mol -> mass of one particle, kcal/mol -> energy of one particle
        return q * avogadro ** q.dimensionality.get("[substance]", 0)

    length = per_particle(Q(1.0, spec["length"][0]))
    mass = per_particle(Q(1.0, spec["mass"][0]))
    energy = per_particle(Q(1.0, spec["energy"][0]))
    tau = (mass * length ** 2 / energy) ** 0.5
    internal = {"length": length, "mass": mass, "energy": energy, "time": tau,
                "temperature": energy}
    user = {"length": length, "mass": mass, "energy": energy,
            "time": Q(1.0, spec["time"][0]),
            "temperature": Q(1.0, spec["temperature"][0]) * Q(1.0, "boltzmann_constant")}
    out = {b: float((user[b] / internal[b]).to("dimensionless").magnitude) for b in BASE}
    for key in spec:
        if key not in BASE:
            q_user = per_particle(Q(1.0, spec[key][0]))
            q_internal = _product(internal, parse_dimension(key), Q)
            out[key] = float((q_user / q_internal).to("dimensionless").magnitude)
    return out


def _product(units: dict, exps: tuple, Q):
    q = Q(1.0, "dimensionless")
    for b, e in zip(BASE, exps):
        if e:
            q = q * units[b] ** e
    return q
