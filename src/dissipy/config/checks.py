"""Checks that span several keys of a validated input (types known, pairs covered, seeds).

Each check appends :class:`~dissipy.config.errors.Problem` objects, so that every problem is
reported in one go; they run after the schema has accepted each key on its own.
"""

import math
import os
from itertools import combinations_with_replacement

from .errors import Problem
from .schema import FileFill, LangevinDynamics, RandomFill, pair_entries

WILDCARD = "*"


def expand_types(selector, names) -> list:
    """Type names of one side of a ``types`` pair (``"*"`` is every type)."""
    items = [selector] if isinstance(selector, str) else list(selector)
    out = []
    for t in items:
        out.extend(names if t == WILDCARD else [t])
    return out


def covered_pairs(entries, names) -> set:
    """Unordered type pairs set by a list of entries with ``types``."""
    pairs = set()
    for e in entries:
        for a in expand_types(e.types[0], names):
            for b in expand_types(e.types[1], names):
                pairs.add(tuple(sorted((a, b))))
    return pairs


def _unknown_types(where, selectors, names, problems):
    for k, sel in enumerate(selectors):
        for t in ([sel] if isinstance(sel, str) else sel):
            if t != WILDCARD and t not in names:
                problems.append(Problem(f"{where}[{k}]", f"unknown particle type; "
                                        f"system.types is {names}", t))


def _coverage(where, entries, names, problems, how):
    _ = [_unknown_types(f"{where}[{i}].types", e.types, names, problems)
         for i, e in enumerate(entries)]
    wanted = {tuple(sorted(p)) for p in combinations_with_replacement(names, 2)}
    missing = sorted(wanted - covered_pairs(entries, names))
    if missing:
        shown = ", ".join(f"{a}-{b}" for a, b in missing)
        a, b = missing[0]
        problems.append(Problem(where, f"no parameters for type pair(s) {shown}; add {how} with "
                                f'types = ["{a}", "{b}"] (or ["*", "*"] for every pair)'))


def check_config(cfg, base_dir: str = ".", check_files: bool = True) -> list:
    """Problems that involve several keys of ``cfg``; an empty list if none.

    ``check_files=False`` skips the existence of ``system.fill.path`` (resumed runs).
    """
    problems = []
    sysc = cfg.system
    names = list(sysc.types)
    if len(set(names)) != len(names):
        problems.append(Problem("system.types", "type names must be distinct", names))
    for t in sysc.masses:
        if t not in names:
            problems.append(Problem(f"system.masses.{t}", f"unknown particle type; system.types "
                                    f"is {names}"))
    fill = sysc.fill
    if isinstance(fill, FileFill):
        path = fill.path if os.path.isabs(fill.path) else os.path.join(base_dir, fill.path)
        if check_files and not os.path.isfile(path):
            problems.append(Problem("system.fill.path", f"no such file ({os.path.abspath(path)})",
                                    fill.path))
    else:
        if sysc.box is None:
            problems.append(Problem("system.box", "missing (required unless system.fill.method "
                                    "= \"file\"): the edge lengths [length]"))
        if isinstance(fill, RandomFill) and (fill.n is None) == (fill.density is None):
            problems.append(Problem("system.fill", "give exactly one of n (particle count) or "
                                    "density [1/length^3]"))
        if fill.fractions is not None:
            for t in fill.fractions:
                if t not in names:
                    problems.append(Problem(f"system.fill.fractions.{t}", "unknown particle "
                                            f"type; system.types is {names}"))
            total = sum(fill.fractions.values())
            if not math.isclose(total, 1.0, rel_tol=1e-9):
                problems.append(Problem("system.fill.fractions", f"must sum to 1 (they sum to "
                                        f"{total:g})"))
        if fill.temperature is None and cfg.dynamics.temperature is None:
            problems.append(Problem("system.fill.temperature", "missing: the temperature of the "
                                    "initial velocities (or set dynamics.temperature)"))
        if fill.seed is None and cfg.dynamics.seed is None:
            problems.append(Problem("system.fill.seed", "missing: a seed for the initial state "
                                    "(or set dynamics.seed)"))

    entries = pair_entries(cfg)
    for style, items in entries.items():
        _coverage(f"pair.{style}", items, names, problems, f"[[pair.{style}]]")
    dyn = cfg.dynamics
    thermostat = getattr(dyn, "thermostat", [])
    if thermostat:
        _coverage("dynamics.thermostat", thermostat, names, problems, "[[dynamics.thermostat]]")
    stochastic = bool(thermostat) or isinstance(dyn, LangevinDynamics)
    if not entries and not thermostat:
        problems.append(Problem("pair", "no interaction: give at least one [[pair.<style>]] "
                                "entry or a [[dynamics.thermostat]]"))
    if stochastic:
        for key in ("seed", "temperature"):
            if getattr(dyn, key) is None:
                what = "an integer in [0, 4294967295]" if key == "seed" else "[temperature]"
                problems.append(Problem(f"dynamics.{key}", f"missing: required by the stochastic "
                                        f"integrator {dyn.integrator!r} ({what})"))
    if isinstance(dyn, LangevinDynamics) and isinstance(dyn.gamma, dict):
        for t in dyn.gamma:
            if t not in names:
                problems.append(Problem(f"dynamics.gamma.{t}", f"unknown particle type; "
                                        f"system.types is {names}"))
        for t in sorted(set(names) - set(dyn.gamma)):
            problems.append(Problem(f"dynamics.gamma.{t}", "missing: a friction for every type"))
    rdf = cfg.output.rdf
    if rdf.types is not None:
        _unknown_types("output.rdf.types", rdf.types, names, problems)
        for k, sel in enumerate(rdf.types):
            if not isinstance(sel, str) or sel == WILDCARD:
                problems.append(Problem(f"output.rdf.types[{k}]", "expected one type name", sel))
    return problems
