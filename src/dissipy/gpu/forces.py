"""The pair-force loop on the device: one thread per particle over the full stencil.

Thread ``i`` (a row in (cell, tag) order) visits the 27 cells around its own
(:func:`dissipy.gpu.cells.full_stencil_table`, its own cell first), every row ``j != i`` of
each in row order, and sums the pair forces on ``i`` only: each pair is evaluated twice, by
``i`` and by ``j``, no atomics, so the result is deterministic. The pair terms are those of
the CPU loop (:mod:`dissipy.forces.driver`), with the same functions:

* ``r_ij = q_i - q_j`` to the nearest image (:func:`dissipy.state.geometry.min_image`,
  antisymmetric: the thread of ``j`` sees ``-r_ij`` to the bit);
* the conservative styles through :func:`dissipy.forces.dispatch.conservative_pair`, each
  force ``k`` within its cut-off ``prm[k, t_i, t_j, 0]``;
* with the thermostat, the DPD friction and noise
  ``F^D + F^R = (-gamma chi^2 (e.v) + sigma chi xi / sqrt(dt)) e
  + P_perp (-gamma_perp chi^2 v + sigma_perp chi xi_vec / sqrt(dt))``
  (:func:`_dpd_pair`: the formula and operation order of
  :func:`dissipy.forces.driver._dpd_pair`) with ``chi`` of
  :func:`dissipy.forces.thermostat.weight` and the noise of
  :func:`dissipy.random.dpd_noise.dpd_pair_noise` on ``STREAM_DPD_FORCE`` at the step given
  (the bits the CPU draws in blocks: :mod:`dissipy.random.batch`), symmetric in the tags for
  ``xi``, antisymmetric for ``xi_vec``.

So every pair force is the CPU's to the bit, and the thread of ``j`` gets exactly its
opposite; only the order of the sums over partners differs from the CPU (round-off).

At thermo steps each thread also writes its partial sums ``part[i]`` (:data:`NPART`
columns, as the CPU's per-task partials ``dissipy.forces.driver.NPART``): half of every pair's
energy and virial (``0.5 U``, ``0.5 r_ij (x) F^C_ij``, ``0.5 r_ij (x) (F^D + F^R)_ij``),
summed on the host. A NaN or infinite force or position sets the blow-up flags ``bad``
(:data:`BAD_COUNT` ...) with atomics (count, lowest tag, first step): the kernel never raises.
"""

import math

import numpy as np
from numba import boolean, cuda, float64, int32, int64, njit

from ..forces.dispatch import conservative_pair
from ..forces.partners import BAD_FORCE, BAD_POSITION
from ..forces.thermostat import (TH_EXPONENT, TH_GAMMA, TH_GAMMA_PERP, TH_RCUT, TH_SIGMA,
                                 TH_SIGMA_PERP, weight)
from ..random.dpd_noise import dpd_pair_noise
from ..random.philox import STREAM_DPD_FORCE
from ..state.geometry import min_image
from .runtime import array_view

#: columns of ``part``: energy, Laplacian (0: not summed here), conservative virial
#: (xx, yy, zz, xy, xz, yz), dissipative + random virial (same order)
NPART = 14
#: the blow-up flags: count of rows, lowest tag, first step, what (BAD_POSITION/BAD_FORCE)
BAD_COUNT, BAD_TAG, BAD_STEP, BAD_WHAT = range(4)
NBAD = 4
THREADS = 128
#: wraps the arrays passed to CPU njit functions (identity on a GPU; runtime.array_view)
as_array = array_view()


@njit(cache=True)
def _dpd_pair(vx, vy, vz, ex, ey, ez, chi, th, ti, tj, inv_sqrt_dt, seed, step, tag_i, tag_j,
              gaussian):
    """DPD dissipative + random force on ``i`` of one pair (the CPU's
    :func:`dissipy.forces.driver._dpd_pair`, drawing its noise pair by pair)."""
    ev = ex * vx + ey * vy + ez * vz
    gperp = th[ti, tj, TH_GAMMA_PERP]
    xi, x1, x2, x3 = dpd_pair_noise(seed, STREAM_DPD_FORCE, step, tag_i, tag_j, gaussian,
                                    gperp > 0.0)
    fpar = (-th[ti, tj, TH_GAMMA] * chi * chi * ev
            + th[ti, tj, TH_SIGMA] * chi * xi * inv_sqrt_dt)
    gx = fpar * ex
    gy = fpar * ey
    gz = fpar * ez
    if gperp > 0.0:
        ex3 = ex * x1 + ey * x2 + ez * x3
        a = -gperp * chi * chi
        b = th[ti, tj, TH_SIGMA_PERP] * chi * inv_sqrt_dt
        gx += a * (vx - ev * ex) + b * (x1 - ex3 * ex)
        gy += a * (vy - ev * ey) + b * (x2 - ex3 * ey)
        gz += a * (vz - ev * ez) + b * (x3 - ex3 * ez)
    return gx, gy, gz


def _k_forces(pos, vel, typeid, tags, sorted_cell, cell_start, full, L, periodic, cut_sq,
              styles, prm, tables, nforces, th, with_th, inv_sqrt_dt, seed, step, gaussian,
              thermo, n, forces, part, bad):
    """Forces on row ``i`` (one thread), and its thermo partials when ``thermo``."""
    i = cuda.grid(1)
    if i >= n:
        return
    lx = L[0]
    ly = L[1]
    lz = L[2]
    hx = 0.5 * lx if periodic[0] != 0 else math.inf
    hy = 0.5 * ly if periodic[1] != 0 else math.inf
    hz = 0.5 * lz if periodic[2] != 0 else math.inf
    xi_ = pos[i, 0]
    yi = pos[i, 1]
    zi = pos[i, 2]
    vix = vel[i, 0]
    viy = vel[i, 1]
    viz = vel[i, 2]
    ti = typeid[i]
    tag_i = tags[i]
    c = sorted_cell[i]
    fix = 0.0
    fiy = 0.0
    fiz = 0.0
    energy = 0.0
    cxx = 0.0
    cyy = 0.0
    czz = 0.0
    cxy = 0.0
    cxz = 0.0
    cyz = 0.0
    txx = 0.0
    tyy = 0.0
    tzz = 0.0
    txy = 0.0
    txz = 0.0
    tyz = 0.0
    for k in range(full.shape[1]):
        nc = full[c, k]
        if nc < 0:
            continue
        for j in range(cell_start[nc], cell_start[nc + 1]):
            if j == i:
                continue
            tj = typeid[j]
            dx = min_image(xi_ - pos[j, 0], lx, hx)
            dy = min_image(yi - pos[j, 1], ly, hy)
            dz = min_image(zi - pos[j, 2], lz, hz)
            r2 = dx * dx + dy * dy + dz * dz
            if not r2 < cut_sq[ti, tj]:
                continue
            r = math.sqrt(r2)
            inv_r = 1.0 / r
            fc = 0.0
            for q in range(nforces):
                rc = prm[q, ti, tj, 0]
                if r2 < rc * rc:
                    u, f, _d2u = conservative_pair(styles[q], r, as_array(prm[q, ti, tj]),
                                                       as_array(tables))
                    energy += u
                    fc += f
            a = fc * inv_r
            fx = a * dx
            fy = a * dy
            fz = a * dz
            if thermo:
                cxx += dx * fx
                cyy += dy * fy
                czz += dz * fz
                cxy += dx * fy
                cxz += dx * fz
                cyz += dy * fz
            if with_th:
                rct = th[ti, tj, TH_RCUT]
                if r2 < rct * rct:
                    chi = weight(r, rct, th[ti, tj, TH_EXPONENT])
                    gx, gy, gz = _dpd_pair(vix - vel[j, 0], viy - vel[j, 1], viz - vel[j, 2],
                                           dx * inv_r, dy * inv_r, dz * inv_r, chi,
                                           as_array(th), ti, tj, inv_sqrt_dt, seed, step,
                                           tag_i, tags[j], gaussian)
                    if thermo:
                        txx += dx * gx
                        tyy += dy * gy
                        tzz += dz * gz
                        txy += dx * gy
                        txz += dx * gz
                        tyz += dy * gz
                    fx += gx
                    fy += gy
                    fz += gz
            fix += fx
            fiy += fy
            fiz += fz
    forces[i, 0] = fix
    forces[i, 1] = fiy
    forces[i, 2] = fiz
    if not math.isfinite((fix + fiy + fiz) + (xi_ + yi + zi)):
        cuda.atomic.add(bad, BAD_COUNT, 1)
        cuda.atomic.min(bad, BAD_TAG, tag_i)
        cuda.atomic.min(bad, BAD_STEP, step)
        if not math.isfinite(xi_ + yi + zi):
            cuda.atomic.max(bad, BAD_WHAT, BAD_POSITION)
        else:
            cuda.atomic.max(bad, BAD_WHAT, BAD_FORCE)
    if thermo:
        part[i, 0] = 0.5 * energy
        part[i, 1] = 0.0
        part[i, 2] = 0.5 * cxx
        part[i, 3] = 0.5 * cyy
        part[i, 4] = 0.5 * czz
        part[i, 5] = 0.5 * cxy
        part[i, 6] = 0.5 * cxz
        part[i, 7] = 0.5 * cyz
        part[i, 8] = 0.5 * txx
        part[i, 9] = 0.5 * tyy
        part[i, 10] = 0.5 * tzz
        part[i, 11] = 0.5 * txy
        part[i, 12] = 0.5 * txz
        part[i, 13] = 0.5 * tyz


k_forces = cuda.jit(_k_forces)


def force_types():
    """The argument types of :func:`_k_forces` (for the PTX check)."""
    f1, f2, f3, f4 = float64[:], float64[:, :], float64[:, :, :], float64[:, :, :, :]
    i1 = int64[:]
    return (f2, f2, int32[:], i1, i1, i1, int64[:, :], f1, i1, f2, i1, f4, f3, int64, f3,
            boolean, float64, int64, int64, boolean, boolean, int64, f2, f2, i1)


def ptx_cases():
    """``(name, python function, argument types)`` of this module's kernels."""
    return [("forces.pair_forces", _k_forces, force_types())]


def compute_forces(dev, vel, with_thermostat: bool, thermo: bool = False) -> None:
    """Launch the force loop on ``dev`` (a :class:`~dissipy.gpu.engine.DeviceSystem`):
    ``dev.forces`` at ``dev.noise_step``, friction with the device velocities ``vel``."""
    n = dev.n
    with_th = bool(with_thermostat)
    inv_sqrt_dt = 1.0 / math.sqrt(dev.timestep) if with_th else 0.0
    k_forces[dev.blocks(), THREADS](
        dev.pos, vel, dev.typeid, dev.tags, dev.sorted_cell, dev.cell_start, dev.full_stencil,
        dev.d_L, dev.d_periodic, dev.cut_sq, dev.styles, dev.prm, dev.tables,
        np.int64(dev.nforces), dev.th, with_th, float(inv_sqrt_dt), np.int64(dev.seed),
        np.int64(dev.noise_step), bool(dev.gaussian), bool(thermo), np.int64(n), dev.forces,
        dev.part, dev.bad)
    if thermo:
        dev.virial_has_thermostat = with_th
        dev.thermo_ready = True
