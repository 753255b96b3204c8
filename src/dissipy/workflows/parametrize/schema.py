"""Input of ``dissipy parametrize``: the TOML schema (pydantic v2), and its loader.

Sections (all lengths, energies, masses, times in the reduced units of the fine-grained
model, k_B = 1; see ``docs/parametrize.md`` for every key)::

    [molecule]        sites (type, mass, position), bonds, angles, bond_params, angle_params
    [reference]       n_molecules, density, temperature, timestep, friction, skin, seed
    [[reference.lj]]  types, epsilon, sigma, r_cut (one entry per pair of site types)
    [state_law]       hbar, frequencies (optional; default: from the normal modes), mesoscale
    [force_matching]  equilibrate_steps, steps, sample_every, r_max, n_basis, n_blocks
    [sigma]           T_ext, T_int, steps, sample_every, replicas, guess, dpde_steps, ...
    [kappa]           enabled, dT, steps, sample_every, replicas, guess, fit_from, ...
    [dpde]            timestep, integrator, r_cut, n_particles, seed
"""

from typing import Annotated, Literal

from pydantic import Field, PrivateAttr, ValidationError, model_validator

from ...config.errors import ConfigError, Problem, problems_from_validation
from ...config.loader import apply_overrides, read_toml
from ...config.schema import NonNegInt, NonNegReal, PosInt, PosReal, Seed, Strict, TypeName
from pathlib import Path

Vector3 = Annotated[list[float], Field(min_length=3, max_length=3)]


class Site(Strict):
    type: TypeName
    mass: PosReal                          # [mass]
    position: Vector3                      # [length]


class BondParams(Strict):
    k: NonNegReal                          # [energy/length^2], E = k/2 (r - r0)^2
    r0: PosReal                            # [length]


class AngleParams(Strict):
    k: NonNegReal                          # [energy/rad^2], E = k/2 (theta - theta0)^2
    theta0: Annotated[float, Field(gt=0, le=180)]  # [degrees]


class Molecule(Strict):
    sites: Annotated[list[Site], Field(min_length=1)]
    bonds: list[Annotated[list[int | str], Field(min_length=3, max_length=3)]] = []
    angles: list[Annotated[list[int | str], Field(min_length=4, max_length=4)]] = []
    bond_params: dict[str, BondParams] = {}
    angle_params: dict[str, AngleParams] = {}


class LJEntry(Strict):
    types: Annotated[list[TypeName], Field(min_length=2, max_length=2)]
    epsilon: NonNegReal                    # [energy]
    sigma: PosReal                         # [length]
    r_cut: PosReal                         # [length]


class Reference(Strict):
    n_molecules: PosInt
    density: PosReal                       # molecules per volume [1/length^3]
    temperature: PosReal                   # equilibrium temperature of force matching
    timestep: PosReal                      # [time]
    friction: PosReal = 1.0                # Langevin friction of equilibrations [mass/time]
    skin: PosReal = 0.3                    # [length]
    seed: Seed = 1
    lj: Annotated[list[LJEntry], Field(min_length=1)]


class StateLawSection(Strict):
    hbar: PosReal | None = None            # reduced Planck constant hbar/(sigma sqrt(m eps))
    frequencies: list[PosReal] | None = None  # angular frequencies [1/time]; default: modes
    # which law the DPDE input uses: the classical one the reference samples (default), or
    # the Bose-Einstein one of the real molecule (needs hbar)
    mesoscale: Literal["classical", "bose_einstein"] = "classical"


class ForceMatching(Strict):
    equilibrate_steps: NonNegInt = 2000
    steps: PosInt = 10000
    sample_every: PosInt = 20
    r_max: PosReal                         # cut-off of the fitted potential [length]
    r_min: PosReal | None = None           # default: just below the closest sampled pair
    n_basis: PosInt = 30
    n_blocks: Annotated[int, Field(ge=2)] = 5


class SigmaSection(Strict):
    T_ext: PosReal                         # external start temperature
    T_int: PosReal                         # internal start temperature
    steps: PosInt = 400                    # reference NVE steps
    sample_every: PosInt = 2
    equilibrate_steps: NonNegInt = 2000
    replicas: PosInt = 3
    guess: PosReal = 1.0                   # first DPDE sigma [sqrt(mass energy/time)]
    dpde_steps: PosInt | None = None       # default: the same time span as the reference
    dpde_replicas: PosInt = 2
    max_runs: Annotated[int, Field(ge=2, le=10)] = 4


class KappaSection(Strict):
    enabled: bool = True
    dT: PosReal = 1.0                      # initial internal-temperature difference
    steps: PosInt = 3000
    sample_every: PosInt = 20
    equilibrate_steps: NonNegInt = 2000
    replicas: PosInt = 3
    guess: PosReal = 1.0                   # first non-zero kappa [energy^2/time]
    # fit the slow (conduction) part only: start the fit this many sigma relaxation times in
    fit_from: NonNegReal = 3.0
    dpde_replicas: PosInt = 2
    max_runs: Annotated[int, Field(ge=2, le=10)] = 4
    aspect: Vector3 = [2.0, 1.0, 1.0]


class DPDESection(Strict):
    timestep: PosReal                      # [time]
    integrator: Literal["dpde_metropolis", "dpde_shardlow"] = "dpde_metropolis"
    r_cut: PosReal | None = None           # thermostat cut-off; default force_matching.r_max
    n_particles: PosInt | None = None      # default reference.n_molecules
    seed: Seed = 2
    verify_steps: PosInt | None = None     # steps of the written input's run
    check_replicas: Annotated[int, Field(ge=2)] = 4  # runs of it (seeds changed) for the check


class ParametrizeConfig(Strict):
    title: str = "DPDE parametrization"
    units: Literal["reduced"] = "reduced"
    molecule: Molecule
    reference: Reference
    state_law: StateLawSection = StateLawSection()
    force_matching: ForceMatching
    sigma: SigmaSection
    kappa: KappaSection = KappaSection()
    dpde: DPDESection
    _source: str = PrivateAttr("<string>")

    @property
    def source(self) -> str:
        """Where the input came from (file path)."""
        return self._source

    @model_validator(mode="after")
    def _cross(self):
        problems = []
        types = {s.type for s in self.molecule.sites}
        seen = set()
        for k, e in enumerate(self.reference.lj):
            for t in e.types:
                if t not in types:
                    problems.append(f"reference.lj[{k}].types: unknown site type {t!r}; the "
                                    f"molecule has {sorted(types)}")
            seen.add(frozenset(e.types))
        missing = [(a, b) for a in sorted(types) for b in sorted(types)
                   if a <= b and frozenset((a, b)) not in seen]
        if missing:
            problems.append(f"reference.lj: no entry for site-type pairs {missing}; every pair "
                            "of site types needs epsilon, sigma, r_cut")
        if self.state_law.mesoscale == "bose_einstein" and self.state_law.hbar is None:
            problems.append("state_law.mesoscale = 'bose_einstein' needs state_law.hbar")
        if problems:
            raise ValueError("; ".join(problems))
        return self


def load_parametrize(path, overrides=(), model=None, check_data=None):
    """Read and validate a ``dissipy parametrize`` input; every problem in one error.

    ``model`` (default :class:`ParametrizeConfig`) validates the data; inputs that extend
    this one (e.g. :mod:`dissipy.workflows.shock.compare_schema`) pass their own model and
    ``check_data(data) -> list[Problem]``, run on the raw data after the overrides.
    """

    model = ParametrizeConfig if model is None else model
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError([Problem("", f"cannot read the input file: {exc}")], str(path)) from None
    data = read_toml(text, str(path))
    problems = apply_overrides(data, overrides)
    if not problems and check_data is not None:
        problems = check_data(data)
    if problems:
        raise ConfigError(problems, str(path))
    try:
        cfg = model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(problems_from_validation(exc, model), str(path)) from None
    cfg._source = str(path)
    return cfg
