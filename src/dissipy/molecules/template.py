"""One molecule: its sites (types, masses, geometry), bonds, angles and their parameters.

A :class:`MoleculeTemplate` is what the user describes once (in Python or in the
``[molecule]`` table of a ``dissipy parametrize`` input); :func:`molecular_liquid`
(:mod:`.builders`) copies it into a box, and :mod:`dissipy.molecules.modes` takes its normal
modes.
"""

from dataclasses import dataclass, field

import numpy as np

from .. import validation as v
from ..errors import InputError
from .topology import Topology


@dataclass
class MoleculeTemplate:
    """A flexible molecule.

    Parameters
    ----------
    site_types : list of str
        Type name of each site (LJ parameters are set per type pair).
    masses : list of float
        Mass of each site [mass].
    positions : (n, 3) array_like
        A geometry of the molecule [length] (need not be the exact minimum: normal modes
        minimise first).
    bonds : list of (int, int, str)
        Site indices (0-based, within the molecule) and bond type name.
    angles : list of (int, int, int, str)
        Site indices ``(i, j, k)``, ``j`` the central site, and angle type name.
    bond_params : dict
        ``{name: {"k": [energy/length^2], "r0": [length]}}``, ``E = k/2 (r - r0)^2``.
    angle_params : dict
        ``{name: {"k": [energy/rad^2], "theta0": [degrees]}}``, ``E = k/2 (theta - theta0)^2``.
    """

    site_types: list
    masses: list
    positions: np.ndarray
    bonds: list = field(default_factory=list)
    angles: list = field(default_factory=list)
    bond_params: dict = field(default_factory=dict)
    angle_params: dict = field(default_factory=dict)

    def __post_init__(self):
        self.site_types = [str(t) for t in self.site_types]
        n = len(self.site_types)
        if n == 0:
            raise InputError("molecule.sites: a molecule needs at least one site")
        self.masses = v.real_vector("molecule.masses", self.masses, positive=True)
        if len(self.masses) != n or np.any(self.masses <= 0):
            raise InputError(f"molecule.masses = {self.masses.tolist()}: expected {n} "
                             "positive masses, one per site")
        pos = np.asarray(self.positions, dtype=np.float64)
        if pos.shape != (n, 3) or not np.all(np.isfinite(pos)):
            raise InputError(f"molecule.positions: shape {pos.shape}, expected ({n}, 3) finite "
                             "coordinates, one row per site")
        self.positions = pos
        self.bonds = [self._entry("bonds", k, b, 2, n) for k, b in enumerate(self.bonds)]
        self.angles = [self._entry("angles", k, a, 3, n) for k, a in enumerate(self.angles)]

    @staticmethod
    def _entry(kind, k, entry, width, n):
        where = f"molecule.{kind}[{k}]"
        try:
            *sites, name = entry
            sites = [int(s) for s in sites]
        except (TypeError, ValueError):
            raise InputError(f"{where} = {entry!r}: expected {width} site indices and a type "
                             "name, e.g. [0, 1, 'CH']") from None
        if len(sites) != width or any(not 0 <= s < n for s in sites) or len(set(sites)) != width:
            raise InputError(f"{where} = {entry!r}: expected {width} distinct site indices in "
                             f"[0, {n - 1}] and a type name")
        return (*sites, str(name))

    @property
    def n_sites(self) -> int:
        """Number of sites."""
        return len(self.site_types)

    @property
    def mass(self) -> float:
        """Total mass [mass] (the mesoparticle mass)."""
        return float(self.masses.sum())

    def topology(self, n_molecules: int) -> Topology:
        """Bonds and angles of ``n_molecules`` copies, site ``a`` of copy ``m`` tagged
        ``m * n_sites + a``."""
        n = self.n_sites
        base = np.arange(n_molecules, dtype=np.int64)[:, None] * n
        bonds = (np.array([b[:2] for b in self.bonds], dtype=np.int64).reshape(1, -1, 2)
                 + base[:, :, None]).reshape(-1, 2)
        angles = (np.array([a[:3] for a in self.angles], dtype=np.int64).reshape(1, -1, 3)
                  + base[:, :, None]).reshape(-1, 3)
        return Topology(bonds, [b[2] for b in self.bonds] * n_molecules, angles,
                        [a[3] for a in self.angles] * n_molecules, self.bond_params,
                        self.angle_params)

    def bonded_arrays(self):
        """``(bonds, bond_type, bond_params, angles, angle_type, angle_params)`` of one molecule
        (site indices), for :mod:`dissipy.molecules.modes`."""
        topo = self.topology(1)
        rows_b, type_b, _ = topo._table("bond", topo.bond_types, topo.bond_params, ("k", "r0"))
        rows_a, type_a, _ = topo._table("angle", topo.angle_types, topo.angle_params,
                                        ("k", "theta0"))
        return topo.bonds, type_b, rows_b, topo.angles, type_a, rows_a

    @classmethod
    def from_dict(cls, d: dict) -> "MoleculeTemplate":
        """From the ``[molecule]`` table of an input file (see ``docs/parametrize.md``)."""
        sites = d.get("sites", [])
        return cls(site_types=[s["type"] for s in sites], masses=[s["mass"] for s in sites],
                   positions=[s["position"] for s in sites], bonds=d.get("bonds", []),
                   angles=d.get("angles", []), bond_params=d.get("bond_params", {}),
                   angle_params=d.get("angle_params", {}))
