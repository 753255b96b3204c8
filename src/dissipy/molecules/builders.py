"""Fill a box with copies of a molecule: :func:`molecular_liquid`.

Molecule centres of mass sit on a simple-cubic grid (a random subset of its sites when the
number of molecules is not a cube), each copy randomly rotated (uniform on SO(3),
:class:`scipy.spatial.transform.Rotation`), site velocities Maxwell-Boltzmann at the given
temperature with zero total momentum. Sites of neighbouring molecules may overlap at liquid
densities: relax them with :func:`dissipy.dynamics.minimize.relax_overlaps` before dynamics.
"""

import numpy as np
from scipy.spatial.transform import Rotation

from .. import validation as v
from ..errors import InputError
from ..state.box import Box
from ..state.builders import maxwell_boltzmann
from ..state.state import State
from .template import MoleculeTemplate


def molecular_liquid(template: MoleculeTemplate, n_molecules: int, density: float,
                     temperature: float, seed: int, aspect=(1.0, 1.0, 1.0)):
    """A periodic box of ``n_molecules`` copies of ``template``.

    Parameters
    ----------
    template : MoleculeTemplate
    n_molecules : int
    density : float
        Molecules per volume [1/length^3].
    temperature : float
        Site velocities from Maxwell-Boltzmann at ``k_B T`` [energy].
    seed : int
        Seed of the placement, rotations and velocities (NumPy ``default_rng``).
    aspect : (float, float, float)
        Box edge ratios ``Lx : Ly : Lz`` (e.g. ``(2, 1, 1)`` for the two-halves experiment).

    Returns
    -------
    state : State
        Sites with ``state.molecule`` (molecule ``m`` holds tags ``m n_sites .. (m+1) n_sites - 1``),
        positions not yet wrapped (the first neighbour-list build wraps them and counts the
        images, so molecules stay whole in unwrapped coordinates).
    box : Box
    topology : Topology
    """
    if not isinstance(template, MoleculeTemplate):
        raise InputError(f"template: expected a MoleculeTemplate, got {type(template).__name__}")
    n_mol = v.integer("n_molecules", n_molecules, minimum=1)
    rho = v.positive_real("density", density)
    v.nonnegative_real("temperature", temperature)
    rng = np.random.default_rng(v.seed("seed", seed))
    aspect = v.real_vector("aspect", aspect, positive=True)
    if aspect.shape != (3,):
        raise InputError(f"aspect = {aspect.tolist()}: expected three edge ratios")
    scale = (n_mol / rho / aspect.prod()) ** (1.0 / 3.0)
    lengths = aspect * scale
    # a grid with at least n_mol points and spacing as even as the aspect allows
    per_axis = np.ceil(lengths / (lengths.prod() / n_mol) ** (1.0 / 3.0)).astype(int)
    grid = np.maximum(per_axis, 1)
    points = np.stack(np.meshgrid(*[np.arange(g) for g in grid], indexing="ij"),
                      axis=-1).reshape(-1, 3)
    chosen = np.sort(rng.choice(len(points), size=n_mol, replace=False))
    com = (points[chosen] + 0.5) * (lengths / grid)
    n = template.n_sites
    m = template.masses
    body = template.positions - (m[:, None] * template.positions).sum(axis=0) / m.sum()
    rot = Rotation.random(n_mol, random_state=rng).as_matrix()          # (n_mol, 3, 3)
    pos = (com[:, None, :] + np.einsum("mij,aj->mai", rot, body)).reshape(-1, 3)
    masses = np.tile(m, n_mol)
    names = list(dict.fromkeys(template.site_types))
    typeid = np.tile([names.index(t) for t in template.site_types], n_mol)
    vel = maxwell_boltzmann(masses, temperature, rng)
    state = State(pos, vel, masses, typeid, names,
                  molecule=np.repeat(np.arange(n_mol, dtype=np.int64), n))
    return state, Box(tuple(float(x) for x in lengths)), template.topology(n_mol)
