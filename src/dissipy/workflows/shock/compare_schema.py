"""Input of the shock comparison (:mod:`dissipy.workflows.shock.compare`): the schema and its loader.

The file is a ``dissipy parametrize`` input (the same ``[molecule]``, ``[reference]``,
``[state_law]``, ``[force_matching]``, ``[sigma]``, ``[kappa]``, ``[dpde]`` sections,
:mod:`dissipy.workflows.parametrize.schema`, validated by the same models) plus a ``[shock]`` section.
With ``shock.parametrization`` naming an existing ``dissipy parametrize`` output, the sections
that only the chain needs (``force_matching``, ``sigma``, ``kappa``, ``dpde``) may be left
out; ``[molecule]`` and ``[reference]`` are always needed (the fine-grained shock runs
them). Reduced units of the fine-grained model throughout (k_B = 1)::

    [shock]
    parametrization = "../out/parametrize_small"   # optional: reuse this output
    piston_velocity = 3.0            # [velocity]; or a list: one comparison per speed
    length = 60.0                    # box edge along the shock axis x [length]
    cross_section = [8.0, 8.0]       # box edges along y and z (periodic) [length]
    # n_molecules = 960              # or density = 0.25; default reference.density
    time = 8.0                       # run time of every model [time]
    bin_width = 2.0                  # profile bins [length]
    every = 100                      # profiles every M steps of reference.timestep
    equilibrate_steps = 1000         # Langevin steps of the reference between fixed walls
    models = ["reference", "dpde", "dpd", "conservative"]
    [shock.dpd]                      # the plain (isothermal) DPD model
    # gamma = ...                    # default sigma^2 / (2 T0)
    [shock.analysis]                 # dissipy.shock.analysis.analyze_shock settings
    t_min = 1.0

Every problem is reported at once, each naming the key, its value and what is valid
(:class:`dissipy.config.errors.ConfigError`).
"""

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, PrivateAttr

from ...config.errors import ConfigError, Problem
from ...config.schema import NonNegInt, NonNegReal, PosInt, PosReal, Seed, Strict
from ..parametrize.schema import (DPDESection, ForceMatching, KappaSection, ParametrizeConfig,
                                  SigmaSection, load_parametrize)

#: the models a comparison may run (see :mod:`dissipy.workflows.shock.compare`)
MODELS = ("reference", "dpde", "dpd", "conservative")
#: the sections of a parametrize input that only the chain itself needs
CHAIN_SECTIONS = ("force_matching", "sigma", "dpde")


class DPDVariant(Strict):
    """``[shock.dpd]``: the plain DPD model (isothermal thermostat, no internal energy)."""

    gamma: PosReal | None = None           # friction [mass/time]; default sigma^2 / (2 T0)
    r_cut: PosReal | None = None           # thermostat cut-off; default the DPDE one's
    integrator: Literal["shardlow"] = "shardlow"


class AnalysisSection(Strict):
    """``[shock.analysis]``: options of :func:`dissipy.shock.analysis.analyze_shock`."""

    t_min: NonNegReal | None = None        # profiles before this time left out [time]
    piston_margin: PosReal | None = None   # [length]; default 3 bin widths
    front_margin: PosReal | None = None    # [length]; default 4 bin widths
    wall_margin: PosReal | None = None     # [length]; default 3 bin widths
    smooth: PosInt = 3                     # bins of the front's moving average
    # bins left out at each end of the occupied span in the front search: the layered
    # bins at the walls can pass for a front (one such output ends the analysed series)
    exclude: NonNegInt = 4
    hold: PosInt = 2                       # bins that must lie behind the front's midpoint
    n_blocks: Annotated[int, Field(ge=2)] = 10


class ShockSection(Strict):
    """``[shock]``: the piston shock run in every model (module docstring)."""

    parametrization: str | None = None     # a dissipy parametrize output directory
    piston_velocity: PosReal | Annotated[list[PosReal], Field(min_length=1)]
    length: PosReal                        # Lx [length]
    cross_section: Annotated[list[PosReal], Field(min_length=2, max_length=2)]
    n_molecules: PosInt | None = None
    density: PosReal | None = None         # molecules per volume; default reference.density
    temperature: PosReal | None = None     # T0; default reference.temperature
    time: PosReal                          # [time]
    bin_width: PosReal = 2.0               # [length]
    every: PosInt = 100                    # profile interval [steps of reference.timestep]
    equilibrate_steps: NonNegInt = 1000    # reference: Langevin between fixed walls
    cg_equilibrate_steps: NonNegInt = 200  # mesoscale models: Langevin from the mapped start
    cg_timestep: PosReal | None = None     # default the parametrization's dpde.timestep
    models: Annotated[list[Literal["reference", "dpde", "dpd", "conservative"]],
                      Field(min_length=1)] = list(MODELS)
    compare_time: PosReal | None = None    # time of compare_profiles.png; default: the last
    #                                        output before the first front nears the far end
    seed: Seed = 11
    check_parametrization: bool = False    # run dissipy parametrize's own check if it runs
    dpd: DPDVariant = DPDVariant()
    analysis: AnalysisSection = AnalysisSection()

    @property
    def velocities(self) -> list:
        """The piston speeds as a list."""
        u = self.piston_velocity
        return [float(x) for x in (u if isinstance(u, list) else [u])]


class ShockCompareConfig(ParametrizeConfig):
    """A ``dissipy parametrize`` input plus ``[shock]`` (module docstring)."""

    force_matching: ForceMatching | None = None
    sigma: SigmaSection | None = None
    kappa: KappaSection = KappaSection()
    dpde: DPDESection | None = None
    shock: ShockSection
    _base_dir: str = PrivateAttr(".")

    @property
    def base_dir(self) -> Path:
        """Directory of the input file (relative paths are relative to it)."""
        return Path(self._base_dir)

    def parametrization_dir(self) -> Path | None:
        """``shock.parametrization`` resolved against the input's directory, or None."""
        p = self.shock.parametrization
        if p is None:
            return None
        path = Path(p).expanduser()
        return path if path.is_absolute() else self.base_dir / path

    def parametrize_data(self) -> dict:
        """The parametrize sections as plain data (the input of ``dissipy parametrize``)."""
        return self.model_dump(exclude={"shock"}, exclude_none=True)


def cross_check(cfg: ShockCompareConfig) -> list:
    """Problems that need several keys (each a :class:`Problem` naming a key and its value)."""
    s, r = cfg.shock, cfg.reference
    problems = []
    if cfg.parametrization_dir() is None:
        for name in CHAIN_SECTIONS:
            if getattr(cfg, name) is None:
                problems.append(Problem(name, "missing section: without shock.parametrization "
                                        "(an existing dissipy parametrize output) the chain "
                                        f"runs first and needs [{name}]"))
    else:
        d = cfg.parametrization_dir()
        if not d.is_dir():
            problems.append(Problem("shock.parametrization", f"no such directory ({d}); give "
                                    "the output directory of dissipy parametrize (holding "
                                    "dpde_input.toml and cg_potential.table), or leave the key "
                                    "out to run the chain", s.parametrization))
        elif not (d / "dpde_input.toml").is_file():
            problems.append(Problem("shock.parametrization", f"{d} holds no dpde_input.toml: "
                                    "not a dissipy parametrize output", s.parametrization))
    if s.n_molecules is not None and s.density is not None:
        problems.append(Problem("shock.density", "give shock.n_molecules or shock.density, not "
                                f"both (n_molecules = {s.n_molecules})", s.density))
    cut = max(e.r_cut for e in r.lj)
    for k, edge in enumerate(s.cross_section):
        if edge < 2.0 * cut:
            problems.append(Problem(f"shock.cross_section[{k}]", f"shorter than twice the "
                                    f"largest Lennard-Jones cut-off (2 x {cut:g}); the "
                                    "periodic edges must be at least that", edge))
    if cfg.force_matching is not None:
        for k, edge in enumerate(s.cross_section):
            if edge < 2.0 * cfg.force_matching.r_max:
                problems.append(Problem(f"shock.cross_section[{k}]", "shorter than twice the "
                                        "cut-off of the fitted potential (2 x "
                                        f"force_matching.r_max = {cfg.force_matching.r_max:g})",
                                        edge))
    for k, u in enumerate(s.velocities):
        if u * s.time >= s.length:
            key = "shock.piston_velocity" + (f"[{k}]" if isinstance(s.piston_velocity, list)
                                             else "")
            problems.append(Problem(key, f"the piston would reach the far wall (u_p time = "
                                    f"{u * s.time:g} >= shock.length = {s.length:g}); use a "
                                    "shorter shock.time or a longer box", u))
    n_out = int(round(s.time / r.timestep)) // s.every
    if n_out < 3:
        problems.append(Problem("shock.every", f"gives {n_out} profile(s) in shock.time = "
                                f"{s.time:g} (reference.timestep = {r.timestep:g}); the shock "
                                "analysis needs at least 3: use a smaller shock.every", s.every))
    if s.compare_time is not None and s.compare_time > s.time:
        problems.append(Problem("shock.compare_time", f"after the end of the runs (shock.time = "
                                f"{s.time:g})", s.compare_time))
    if len(set(s.models)) != len(s.models):
        problems.append(Problem("shock.models", "each model at most once", s.models))
    if s.bin_width * 8 > s.length:
        problems.append(Problem("shock.bin_width", f"leaves fewer than 8 bins along shock.length "
                                f"= {s.length:g}; the front and the two states need more",
                                s.bin_width))
    return problems


def load_shock_compare(path, overrides=()) -> ShockCompareConfig:
    """Read and validate a shock-comparison input; every problem in one :class:`ConfigError`.

    :func:`dissipy.workflows.parametrize.schema.load_parametrize` (TOML, ``--set`` overrides, pydantic
    validation, readable problems) with :class:`ShockCompareConfig` and a check that
    ``[shock]`` is there, then :func:`cross_check`.
    """
    path = Path(path)

    def has_shock(data):
        if "shock" in data:
            return []
        return [Problem("shock", "missing section: a shock comparison needs [shock] "
                        "(piston_velocity, length, cross_section, time, ...); a file without "
                        "it is a dissipy parametrize input")]

    cfg = load_parametrize(path, overrides, model=ShockCompareConfig, check_data=has_shock)
    cfg._base_dir = str(path.parent)
    problems = cross_check(cfg)
    if problems:
        raise ConfigError(problems, str(path))
    return cfg


def parametrize_config(cfg: ShockCompareConfig) -> ParametrizeConfig:
    """The :class:`ParametrizeConfig` of the input's parametrize sections (chain sections set)."""
    out = ParametrizeConfig.model_validate(cfg.parametrize_data())
    out._source = cfg.source
    return out


__all__ = ["MODELS", "AnalysisSection", "DPDVariant", "ShockCompareConfig", "ShockSection",
           "cross_check", "load_shock_compare", "parametrize_config"]
