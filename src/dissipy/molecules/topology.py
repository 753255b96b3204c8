"""Bonds and angles of flexible molecules, with named types and their parameters.

Bonds and angles name their sites by **tag** (global particle id), so they survive the row
permutations of the neighbour-list sort; the kernels (:mod:`.bonded`) look rows up through
``row_of_tag``. Each site carries its molecule id in ``state.molecule``; the Lennard-Jones
(or other pair) interactions act between sites of *different* molecules only, the bonded
terms inside a molecule (the neighbour list drops same-molecule pairs).

Energies: ``E_bond = k/2 (r - r0)^2``, ``E_angle = k/2 (theta - theta0)^2`` (note: LAMMPS
``bond_style harmonic`` writes ``K (r - r0)^2``, so ``K_LAMMPS = k/2``). Angles are given in
degrees here and stored in radians.
"""

import math

import numpy as np

from .. import validation as v
from ..errors import InputError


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


class Topology:
    """Harmonic bonds and angles between tagged sites.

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
        ``{name: {"k": [energy/length^2], "r0": [length]}}``; may also be filled later
        through :attr:`bond_params`.
    angle_params : dict, optional
        ``{name: {"k": [energy/rad^2], "theta0": [degrees]}}``.
    """

    def __init__(self, bonds=(), bond_types=(), angles=(), angle_types=(), bond_params=None,
                 angle_params=None):
        self.bonds = _index_array("Topology.bonds", bonds, 2)
        self.bond_types = _type_names("Topology.bond_types", bond_types, len(self.bonds))
        self.angles = _index_array("Topology.angles", angles, 3)
        self.angle_types = _type_names("Topology.angle_types", angle_types, len(self.angles))
        self.bond_params = dict(bond_params or {})
        self.angle_params = dict(angle_params or {})

    # ------------------------------------------------------------------------------ compile
    def _table(self, kind, names, params, fields):
        """Dense ``(ntypes, 2)`` parameter rows and the type index of every entry."""
        used = sorted(set(names))
        missing = [t for t in used if t not in params]
        if missing:
            raise InputError(f"Topology.{kind}_params: no parameters for {kind} types "
                             f"{missing}; set e.g. topology.{kind}_params[{missing[0]!r}] = "
                             f"{{{', '.join(repr(f) + ': ...' for f in fields)}}}")
        rows = np.zeros((max(len(used), 1), 2))
        for k, t in enumerate(used):
            p = params[t]
            where = f"Topology.{kind}_params[{t!r}]"
            if not isinstance(p, dict) or set(p) != set(fields):
                raise InputError(f"{where} = {p!r}: expected a dict with exactly the keys "
                                 f"{list(fields)}")
            rows[k, 0] = v.nonnegative_real(f"{where}['k']", p["k"])
            if kind == "bond":
                rows[k, 1] = v.positive_real(f"{where}['r0']", p["r0"])
            else:
                theta0 = v.positive_real(f"{where}['theta0']", p["theta0"])
                if theta0 > 180.0:
                    raise InputError(f"{where}['theta0'] = {theta0}: must lie in (0, 180] "
                                     "degrees")
                rows[k, 1] = math.radians(theta0)
        index = np.array([used.index(t) for t in names], dtype=np.int64)
        return rows, index, used

    def compile(self, state):
        """Check against ``state`` and return the kernel arrays.

        Returns
        -------
        dict
            ``bonds``, ``bond_type``, ``bond_params``, ``angles``, ``angle_type``,
            ``angle_params`` (see :mod:`dissipy.molecules.bonded`).
        """
        if not hasattr(state, "molecule"):
            raise InputError("state: a molecular system needs state.molecule (the molecule id "
                             "of every site); build it with dissipy.molecules.molecular_liquid "
                             "or pass molecule=... to State")
        tags = set(state.tags.tolist())
        mol = dict(zip(state.tags.tolist(), state.molecule.tolist()))
        for name, arr in (("bonds", self.bonds), ("angles", self.angles)):
            for row, entry in enumerate(arr):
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
        bond_rows, bond_type, self.bond_type_names = self._table(
            "bond", self.bond_types, self.bond_params, ("k", "r0"))
        angle_rows, angle_type, self.angle_type_names = self._table(
            "angle", self.angle_types, self.angle_params, ("k", "theta0"))
        return {"bonds": self.bonds, "bond_type": bond_type, "bond_params": bond_rows,
                "angles": self.angles, "angle_type": angle_type, "angle_params": angle_rows}

    def to_dict(self) -> dict:
        """Plain-data description (parameters only)."""
        return {"bond_params": self.bond_params, "angle_params": self.angle_params,
                "n_bonds": len(self.bonds), "n_angles": len(self.angles)}
