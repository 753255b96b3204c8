"""Bonds and angles of flexible molecules, with named types, styles and parameters.

Bonds and angles name their sites by **tag** (global particle id), so they survive the row
permutations of the neighbour-list sort; the kernels (:mod:`.bonded`) look rows up through
``row_of_tag``. Each site carries its molecule id in ``state.molecule``.

Styles (declared once, in :data:`BOND_STYLES` and :data:`ANGLE_STYLES`: name, kernel index,
parameters with their units, the energy, the reference)::

    bond  "harmonic": E = k/2 (r - r0)^2                       {"k", "r0"}
    bond  "fene":     E = -k R0^2/2 ln(1 - (r/R0)^2)           {"k", "r_max" (= R0),
                          + 4 eps [(sigma/r)^12 - (sigma/r)^6] + eps   "epsilon" = 0,
                            for r < 2^(1/6) sigma (eps > 0 only)        "sigma" = 1}
    angle "harmonic": E = k/2 (theta - theta0)^2               {"k", "theta0" [degrees]}
    angle "cosine":   E = k (1 + cos theta)                    {"k"}

A parameter dict may name its style (``"style": "fene"``); without one it is harmonic
(``{"k": ..., "r0": ...}``, the fine-grained engine's format). Note: LAMMPS ``bond_style
harmonic`` writes ``K (r - r0)^2``, so ``K_LAMMPS = k/2``; FENE and cosine use LAMMPS's ``K``
unchanged. Angles are given in degrees here and stored in radians.

Exclusions (which pairs of a molecule the *pair* forces leave out, :data:`EXCLUSIONS`):

* ``"molecule"`` (default): every pair of sites of one molecule: the intramolecular
  interactions are the bonded terms only (the fine-grained engine; LAMMPS
  ``special_bonds lj 0 0 0`` for small molecules);
* ``"bonds"``: only the directly bonded pairs (LAMMPS ``special_bonds lj 0 1 1``);
* ``"none"``: every pair keeps its pair forces, bonded or not: the usual DPD polymer of soft
  beads (Groot & Warren, J. Chem. Phys. 107, 4423 (1997); Groot & Madden, J. Chem. Phys.
  108, 8713 (1998)).

An excluded pair is left out of the neighbour list, hence of *every* pair interaction: the
conservative forces, the DPD thermostat and the DPDE/SDPD pair moves alike (as LAMMPS scales
``pair_style dpd`` as a whole by the ``special_bonds lj`` factor). With ``"bonds"`` or
``"molecule"``, nothing keeps two bonded sites apart but their bond (a FENE bond's WCA term,
or a harmonic ``r0 > 0``): soft springs with ``r0 = 0`` and no pair repulsion let the sites
collapse onto each other.
"""

import math
from dataclasses import dataclass

import numpy as np

from .. import validation as v
from ..errors import InputError
from ..neighbor.exclusions import ExcludedPairs
from . import bonded as kern


def _index_array(name, value, width):
    arr = np.asarray(value if len(value) else np.zeros((0, width)), dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != width:
        raise InputError(f"{name}: shape {arr.shape}, expected (M, {width}) site tags")
    if not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)) or np.any(arr < 0):
        raise InputError(f"{name}: expected non-negative integer site tags")
    return arr.astype(np.int64)


def _type_names(name, value, count):
    names = [str(t) for t in value]
    if len(names) != count:
        raise InputError(f"{name}: {len(names)} type names for {count} entries; give one each")
    return names


# ------------------------------------------------------------------------------ style table
def _degrees_0_180(where, value):
    theta0 = v.positive_real(where, value)
    if theta0 > 180.0:
        raise InputError(f"{where} = {value!r}: must lie in (0, 180] degrees")
    return math.radians(theta0)


#: value checks of the parameters: name -> function(where, value) -> stored float
_CHECKS = {"nonnegative": v.nonnegative_real, "positive": v.positive_real,
           "degrees": _degrees_0_180}


@dataclass(frozen=True)
class Param:
    """One parameter of a bonded style: its key, unit, check, default (None: required) and
    meaning."""

    name: str
    unit: str
    check: str
    default: float | None
    doc: str


@dataclass(frozen=True)
class Style:
    """A bonded style: input name, kernel index (:mod:`.bonded`), parameters in the order of
    the coefficient row, the energy, and its reference."""

    name: str
    index: int
    params: tuple
    energy: str
    reference: str

    def coefficients(self, where, p, width):
        """The dense coefficient row of the parameter dict ``p`` (already known to name this
        style); raises :class:`InputError` naming the key, the value and what is valid."""
        keys = [q.name for q in self.params]
        unknown = sorted(set(p) - set(keys) - {"style"})
        if unknown:
            raise InputError(f"{where}: unknown key(s) {unknown} for style {self.name!r}; "
                             f"valid keys: {['style'] + keys}")
        row = np.zeros(width)
        for c, q in enumerate(self.params):
            if q.name not in p:
                if q.default is None:
                    need = [x.name for x in self.params if x.default is None]
                    raise InputError(f"{where} = {p!r}: missing key {q.name!r} ({q.doc} "
                                     f"[{q.unit}]); style {self.name!r} needs {need}")
                row[c] = q.default
            else:
                row[c] = _CHECKS[q.check](f"{where}[{q.name!r}]", p[q.name])
        return row


#: bond styles by input name (:data:`dissipy.molecules.bonded.BOND_HARMONIC`, ...)
BOND_STYLES = {
    "harmonic": Style(
        "harmonic", kern.BOND_HARMONIC,
        (Param("k", "energy/length^2", "nonnegative", None, "spring constant"),
         Param("r0", "length", "nonnegative", None, "rest length")),
        "E = k/2 (r - r0)^2", "LAMMPS bond_style harmonic with K = k/2"),
    "fene": Style(
        "fene", kern.BOND_FENE,
        (Param("k", "energy/length^2", "nonnegative", None, "spring constant K"),
         Param("r_max", "length", "positive", None, "maximum extent R0"),
         Param("epsilon", "energy", "nonnegative", 0.0, "WCA energy (0: no WCA term)"),
         Param("sigma", "length", "positive", 1.0, "WCA diameter")),
        "E = -K R0^2/2 ln(1 - (r/R0)^2) + 4 eps [(sigma/r)^12 - (sigma/r)^6] + eps "
        "(the last terms for r < 2^(1/6) sigma)",
        "Kremer & Grest, J. Chem. Phys. 92, 5057 (1990); LAMMPS bond_style fene"),
}

#: angle styles by input name (:data:`dissipy.molecules.bonded.ANGLE_HARMONIC`, ...)
ANGLE_STYLES = {
    "harmonic": Style(
        "harmonic", kern.ANGLE_HARMONIC,
        (Param("k", "energy/rad^2", "nonnegative", None, "bending constant"),
         Param("theta0", "degrees", "degrees", None, "rest angle in (0, 180]")),
        "E = k/2 (theta - theta0)^2", "LAMMPS angle_style harmonic with K = k/2"),
    "cosine": Style(
        "cosine", kern.ANGLE_COSINE,
        (Param("k", "energy", "nonnegative", None, "bending constant K"),),
        "E = K (1 + cos theta) (minimum at 180 degrees)", "LAMMPS angle_style cosine"),
}

#: the exclusion modes of :class:`Topology` (module docstring)
EXCLUSIONS = {
    "molecule": "every pair of sites of one molecule is left out of the pair forces",
    "bonds": "only directly bonded pairs are left out (LAMMPS special_bonds lj 0 1 1)",
    "none": "every pair keeps its pair forces (DPD polymers)",
}


def _style_of(kind, where, p, styles):
    if not isinstance(p, dict):
        raise InputError(f"{where} = {p!r}: expected a dict of parameters, e.g. "
                         f"{_example(kind)}")
    name = p.get("style", "harmonic")
    if name not in styles:
        raise InputError(f"{where}['style'] = {name!r}: unknown {kind} style; valid: "
                         f"{sorted(styles)}")
    return styles[name]


def _example(kind):
    return ("{'k': ..., 'r0': ...} or {'style': 'fene', 'k': ..., 'r_max': ...}" if kind == "bond"
            else "{'k': ..., 'theta0': ...} or {'style': 'cosine', 'k': ...}")


class Topology:
    """Bonds and angles between tagged sites, their styles and the pair exclusions.

    Parameters
    ----------
    bonds : (M, 2) array_like of int
        Site tags ``(i, j)`` of each bond.
    bond_types : sequence of str
        Type name of each bond (keys of ``bond_params``).
    angles : (K, 3) array_like of int
        Site tags ``(i, j, k)`` of each angle, ``j`` the central site.
    angle_types : sequence of str
        Type name of each angle (keys of ``angle_params``).
    bond_params : dict, optional
        ``{name: params}`` with ``params`` ``{"k": [energy/length^2], "r0": [length]}``
        (harmonic, optionally ``"style": "harmonic"``) or ``{"style": "fene", "k":
        [energy/length^2], "r_max": [length], "epsilon": [energy] (default 0), "sigma":
        [length] (default 1)}`` (:data:`BOND_STYLES`); may also be filled later through
        :attr:`bond_params`.
    angle_params : dict, optional
        ``{name: params}`` with ``params`` ``{"k": [energy/rad^2], "theta0": [degrees]}``
        (harmonic, optionally ``"style": "harmonic"``) or ``{"style": "cosine", "k":
        [energy]}`` (:data:`ANGLE_STYLES`).
    exclusions : {"molecule", "bonds", "none"}
        Which pairs of a molecule the pair forces leave out (module docstring): every pair
        of the molecule (default), the bonded pairs only, or none.

    Notes
    -----
    Everything is checked by :meth:`compile` (the :class:`~dissipy.Simulation` constructor
    calls it), before any kernel runs; ``exclusions`` here.
    """

    def __init__(self, bonds=(), bond_types=(), angles=(), angle_types=(), bond_params=None,
                 angle_params=None, exclusions="molecule"):
        self.bonds = _index_array("Topology.bonds", bonds, 2)
        self.bond_types = _type_names("Topology.bond_types", bond_types, len(self.bonds))
        self.angles = _index_array("Topology.angles", angles, 3)
        self.angle_types = _type_names("Topology.angle_types", angle_types, len(self.angles))
        self.bond_params = dict(bond_params or {})
        self.angle_params = dict(angle_params or {})
        if not isinstance(exclusions, str) or exclusions not in EXCLUSIONS:
            valid = "; ".join(f"{k!r}: {d}" for k, d in EXCLUSIONS.items())
            raise InputError(f"Topology.exclusions = {exclusions!r}: expected one of "
                             f"{list(EXCLUSIONS)} ({valid})")
        self.exclusions = exclusions

    # ------------------------------------------------------------------------------ compile
    def _styled_table(self, kind, names, params, styles, width):
        """``(style (nt,), coeffs (nt, width), index (M,), used names)`` of the used types."""
        used = sorted(set(names))
        missing = [t for t in used if t not in params]
        if missing:
            raise InputError(f"Topology.{kind}_params: no parameters for {kind} types "
                             f"{missing}; set e.g. topology.{kind}_params[{missing[0]!r}] = "
                             f"{_example(kind)}")
        nt = max(len(used), 1)
        style = np.zeros(nt, np.int64)
        coeffs = np.zeros((nt, width))
        for k, t in enumerate(used):
            where = f"Topology.{kind}_params[{t!r}]"
            st = _style_of(kind, where, params[t], styles)
            style[k] = st.index
            coeffs[k] = st.coefficients(where, params[t], width)
        index = np.array([used.index(t) for t in names], dtype=np.int64)
        return style, coeffs, index, used

    def _table(self, kind, names, params, fields):
        """Dense ``(ntypes, 2)`` harmonic rows ``[k, r0]`` (``[k, theta0 (rad)]``) and the type
        index of every entry (harmonic styles only: the normal modes of
        :mod:`dissipy.molecules.modes`)."""
        styles = BOND_STYLES if kind == "bond" else ANGLE_STYLES
        width = kern.NBOND_COEFFS if kind == "bond" else kern.NANGLE_COEFFS
        style, coeffs, index, used = self._styled_table(kind, names, params, styles, width)
        other = [t for t, s in zip(used, style) if s != 0]
        if other:
            raise InputError(f"Topology.{kind}_params[{other[0]!r}]: style "
                             f"{params[other[0]].get('style')!r}; only harmonic {kind}s have "
                             f"the {list(fields)} rows needed here")
        return np.ascontiguousarray(coeffs[:, :2]), index, used

    def compile(self, state, sites: bool = True):
        """Check against ``state`` and return the kernel arrays.

        ``sites`` False: the tags and molecules of the sites are not checked against
        ``state`` (a few template rows of a distributed run resumed from a checkpoint, whose
        run checked them; only a site repeated in one entry is refused).

        Returns
        -------
        dict
            ``bonds``, ``bond_type``, ``bond_style``, ``bond_coeffs``, ``angles``,
            ``angle_type``, ``angle_style``, ``angle_coeffs`` (see
            :func:`dissipy.molecules.bonded.bond_forces` and
            :func:`~dissipy.molecules.bonded.angle_forces`), ``bond_type_names``,
            ``angle_type_names``, ``exclusions``, and the harmonic rows ``bond_params``
            ``[k, r0]`` and ``angle_params`` ``[k, theta0]`` of the harmonic kernels
            (:func:`~dissipy.molecules.bonded.harmonic_bonds`; NaN in the rows of types of
            other styles).
        """
        if not hasattr(state, "molecule"):
            raise InputError("state: a molecular system needs state.molecule (the molecule id "
                             "of every site); build it with dissipy.molecules.molecular_liquid "
                             "or pass molecule=... to State")
        tags = set(state.tags.tolist())
        mol = dict(zip(state.tags.tolist(), state.molecule.tolist()))
        for name, arr in (("bonds", self.bonds), ("angles", self.angles)):
            for row, entry in enumerate(arr):
                if not sites:
                    if len(set(entry.tolist())) != len(entry):
                        raise InputError(f"Topology.{name}[{row}] = {entry.tolist()}: a "
                                         "site appears twice")
                    continue
                unknown = [int(t) for t in entry if int(t) not in tags]
                if unknown:
                    raise InputError(f"Topology.{name}[{row}] = {entry.tolist()}: tag(s) "
                                     f"{unknown} are not in the state")
                if len(set(entry.tolist())) != len(entry):
                    raise InputError(f"Topology.{name}[{row}] = {entry.tolist()}: a site "
                                     "appears twice")
                if len({mol[int(t)] for t in entry}) != 1:
                    raise InputError(f"Topology.{name}[{row}] = {entry.tolist()}: sites of "
                                     "different molecules; bonded terms act inside a molecule")
        b_style, b_coeffs, bond_type, self.bond_type_names = self._styled_table(
            "bond", self.bond_types, self.bond_params, BOND_STYLES, kern.NBOND_COEFFS)
        a_style, a_coeffs, angle_type, self.angle_type_names = self._styled_table(
            "angle", self.angle_types, self.angle_params, ANGLE_STYLES, kern.NANGLE_COEFFS)
        b_rows = np.where((b_style == kern.BOND_HARMONIC)[:, None], b_coeffs[:, :2], np.nan)
        a_rows = np.where((a_style == kern.ANGLE_HARMONIC)[:, None], a_coeffs[:, :2], np.nan)
        return {"bonds": self.bonds, "bond_type": bond_type, "bond_style": b_style,
                "bond_coeffs": b_coeffs, "bond_params": np.ascontiguousarray(b_rows),
                "angles": self.angles, "angle_type": angle_type, "angle_style": a_style,
                "angle_coeffs": a_coeffs, "angle_params": np.ascontiguousarray(a_rows),
                "bond_type_names": list(self.bond_type_names),
                "angle_type_names": list(self.angle_type_names),
                "exclusions": self.exclusions}

    def neighbor_exclusions(self):
        """``(exclude_same_molecule, excluded_pairs)`` for
        :class:`dissipy.neighbor.verlet.NeighborList`: ``(True, None)`` for ``"molecule"``,
        ``(False, ExcludedPairs(bonds))`` for ``"bonds"`` (:mod:`dissipy.neighbor.exclusions`),
        ``(False, None)`` for ``"none"``."""
        if self.exclusions == "molecule":
            return True, None
        if self.exclusions == "bonds":
            return False, ExcludedPairs(self.bonds)
        return False, None

    def to_dict(self) -> dict:
        """Plain-data description (parameters only)."""
        return {"bond_params": self.bond_params, "angle_params": self.angle_params,
                "exclusions": self.exclusions,
                "n_bonds": len(self.bonds), "n_angles": len(self.angles)}
