"""Building an adaptive-resolution fluid: random particles and the mean-field coupled model.

The examples and tests of adaptive resolution start from the same set-up: ``N = n V``
particles of mass ``m`` at uniform random positions in a periodic box (number density
``n`` [1/length^3], box volume ``V``), Maxwell velocities at ``k_B T`` (each component
Gaussian of variance ``k_B T/m``, the total momentum not removed) and internal energies
``eps_i = C k_B T`` (the DPDE ideal law at ``T``), with one soft-DPD material: the DPDE
soft potential ``U(r) = (a r_c/2)(1 - r/r_c)^2`` and the mean-field SDPD equation of state
:func:`dissipy.coupling.mean_field_eos` (Groot & Warren, J. Chem. Phys. 107, 4423 (1997)).
Random positions overlap: relax them (a thermostated warm-up) before measuring.
"""

import numpy as np

from .. import validation as v
from ..sdpd.model import SDPDModel
from ..state.builders import state_from_arrays
from ..state.box import Box
from .model import GROOT_WARREN_ALPHA, CoupledModel, mean_field_eos


def mean_field_model(weight, a, r_cut, heat_capacity, h, *, mass=1.0, kernel="lucy",
                     alpha=GROOT_WARREN_ALPHA, type_name="A"):
    """The coupled model of one soft-DPD material and its mean-field SDPD law.

    Parameters
    ----------
    weight : ResolutionWeight
        Where each representation holds (:mod:`dissipy.coupling.weight`).
    a, r_cut : float
        The DPDE soft potential: amplitude [force] and cut-off ``r_c`` [length].
    heat_capacity : float
        ``C`` [k_B] of the DPDE internal law ``eps = C T`` (and of the SDPD law).
    h : float
        SDPD smoothing length (kernel support) [length].
    mass : float
        Particle mass [mass] (``K = 1``: one SDPD particle per DPDE particle).
    kernel : str
        SDPD smoothing kernel (:data:`dissipy.sdpd.smoothing.KERNELS`).
    alpha : float
        Excess-pressure coefficient of :func:`dissipy.coupling.mean_field_eos`
        (``P = n k_B T + alpha a n^2``; Groot & Warren's 0.101 by default).
    type_name : str
        The one particle type.

    Returns
    -------
    CoupledModel
    """
    eos = mean_field_eos(a, mass, heat_capacity, kernel, h, alpha=alpha)
    return CoupledModel(SDPDModel(h, {type_name: eos}, kernel=kernel), a, r_cut,
                        heat_capacity, weight)


def mean_field_fluid(lengths, weight, *, number_density, kT, a, r_cut, heat_capacity, h,
                     alpha=GROOT_WARREN_ALPHA, kernel="lucy", mass=1.0, seed=None):
    """A random coupled fluid: ``(state, box, model)`` (module docstring).

    Parameters
    ----------
    lengths : sequence of 3 float
        The periodic box [length].
    weight : ResolutionWeight
        As in :func:`mean_field_model`.
    number_density : float
        ``n`` [1/length^3]: ``N = int(n L_x L_y L_z)`` particles.
    kT : float
        ``k_B T`` [energy] of the velocities and of the internal energies ``C k_B T``.
    a, r_cut, heat_capacity, h, alpha, kernel, mass
        As in :func:`mean_field_model`.
    seed : int or None
        Seed of :func:`numpy.random.default_rng`: the positions are drawn first
        (``uniform(0, 1, (N, 3)) * lengths``), then the velocities
        (``normal(0, sqrt(kT/m), (N, 3))``).

    Returns
    -------
    state : State
    box : Box
    model : CoupledModel
    """
    lengths = tuple(v.positive_real(f"lengths[{k}]", x) for k, x in enumerate(lengths))
    n_density = v.positive_real("number_density", number_density)
    kT = v.positive_real("kT", kT)
    C = v.positive_real("heat_capacity", heat_capacity)
    m = v.positive_real("mass", mass)
    rng = np.random.default_rng(seed)
    n = int(n_density * np.prod(lengths))
    state = state_from_arrays(rng.uniform(0, 1, (n, 3)) * np.array(lengths),
                              velocities=rng.normal(0, np.sqrt(kT / m), (n, 3)), masses=m,
                              internal_energy=np.full(n, C * kT))
    model = mean_field_model(weight, a, r_cut, C, h, mass=m, kernel=kernel, alpha=alpha)
    return state, Box(list(lengths)), model
