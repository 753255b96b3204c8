"""Kernel side of the SDPD equations of state: select the EOS by kind id (the one list of kinds).

Every function takes ``(kind, row, table, m, x, rho)`` for one particle of mass ``m`` [mass]
and density ``rho`` [mass/volume]; ``row`` is the type's ``NEOS`` floats and ``table`` its
``(n_rho, n_T, NTABLE_COLUMNS)`` slice of the compiled table (see
:meth:`dissipy.sdpd.eos.EquationsOfState.compile`). A state outside the domain (``rho <= 0``,
``T <= 0``, outside a table, NaN input) gives NaN; kernels never raise.

Particle model (``k_B = 1``, ``corr = row[0]``, 1 with the kinetic correction, else 0; per
unit mass ``f, e, s, c``, fluid pressure ``P_f``)::

    eps = m e - 1.5 corr T,   S = m s - corr (1.5 ln T - ln rho),
    P = P_f - corr rho T / m,  C = m c - 1.5 corr,   c_s^2 = P_rho + P_T^2 T m / (rho^2 C)

Kinds
    ``KIND_IDEAL = 0``, ``KIND_TAIT = 1``, ``KIND_MIE_GRUNEISEN = 2`` share one separable form
    ``f = e_c(rho) + c_v T (1 - ln T) - T phi(rho)`` with a Murnaghan cold part
    ``P_c = (K0/n) [(rho/rho0)^n - 1] + P_b`` and ``phi = -R ln rho + G / rho``::

        row = [corr, c_v, rho0, K0, n, P_b, R, G]

    (ideal gas: ``K0 = P_b = G = 0, rho0 = n = 1``; Tait: ``K0 = rho0 c0^2, R = G = 0``;
    Mie-Gruneisen: ``G = Gamma0 rho0 c_v, R = P_b = 0``). ``KIND_TABLE = 3``: a bicubic Hermite
    interpolant of ``f(rho, T)`` on a rectilinear grid::

        row = [corr, n_rho, n_T, rho_min, rho_max, T_min, T_max, 0]
        table[i, j] = (f, f_rho, f_T, f_rhoT, rho_i, T_j)    (i < n_rho, j < n_T)

    ``T(eps, rho)`` and ``T(S, rho)`` are found by bisection over the T nodes, then a
    safeguarded Newton iteration (bisection fallback) inside the cell; ``e, s, P, C`` are the
    analytic derivatives of the same piecewise polynomial, so ``P = (rho^2/m) d eps/d rho|_S``
    holds to round-off.
"""

import math

import numba as nb
import numpy as np

KIND_IDEAL, KIND_TAIT, KIND_MIE_GRUNEISEN, KIND_TABLE = 0, 1, 2, 3
#: length of a parameter row
NEOS = 8
#: columns of a table node: f, f_rho, f_T, f_rhoT, rho_i, T_j
NTABLE_COLUMNS = 6
_NAN = math.nan
_MAX_ITER = 100

_jit = nb.njit(cache=True, error_model="numpy")
_jit_inline = nb.njit(cache=True, inline="always", error_model="numpy")


# ------------------------------------------------------------------------- separable kinds
@_jit
def _cold(row, rho):
    """``(e_c, P_c, dP_c/drho)`` of the Murnaghan cold part, ``e_c(rho0) = 0``."""
    rho0, k0, n, pb = row[2], row[3], row[4], row[5]
    b = k0 / n
    lx = math.log(rho / rho0)
    a = (n - 1.0) * lx
    g = math.expm1(a) / a if a != 0.0 else 1.0          # ((x^(n-1) - 1)/(n-1)) / ln x
    xn = math.exp(n * lx)
    e_c = b * lx * g / rho0 + (b - pb) * (1.0 / rho - 1.0 / rho0)
    return e_c, b * (xn - 1.0) + pb, k0 * xn / rho


@_jit
def _separable_state(row, m, eps, rho):
    """``(T, P, C, P_rho, P_T)``; NaN when ``rho <= 0`` or ``T <= 0``."""
    corr, cv, r, g = row[0], row[1], row[6], row[7]
    cap = m * cv - 1.5 * corr
    if not (rho > 0.0 and cap > 0.0 and m > 0.0):
        return _NAN, _NAN, _NAN, _NAN, _NAN
    e_c, p_c, dp_c = _cold(row, rho)
    t = (eps - m * e_c) / cap
    if not (t > 0.0 and t < math.inf):
        return _NAN, _NAN, _NAN, _NAN, _NAN
    p_t = r * rho + g - corr * rho / m
    p_rho = dp_c + t * r - corr * t / m
    return t, p_c + t * p_t, cap, p_rho, p_t


@_jit
def _separable_phi(row, m, rho):
    """``m phi(rho) + corr ln rho`` (the density part of S)."""
    return m * (-row[6] * math.log(rho) + row[7] / rho) + row[0] * math.log(rho)


@_jit
def _separable_energy(row, m, s, rho):
    """``eps(S, rho) = m e_c + C exp((S - m phi - corr ln rho) / C)``."""
    cap = m * row[1] - 1.5 * row[0]
    if not (rho > 0.0 and cap > 0.0 and m > 0.0):
        return _NAN
    t = math.exp((s - _separable_phi(row, m, rho)) / cap)
    if not (t > 0.0 and t < math.inf):
        return _NAN
    return m * _cold(row, rho)[0] + cap * t


# ------------------------------------------------------------------------------ table kind
@_jit
def _locate(table, n, rho):
    """Density cell ``i`` with ``rho_i <= rho <= rho_{i+1}`` (``i <= n - 2``), -1 outside."""
    if not (rho >= table[0, 0, 4] and rho <= table[n - 1, 0, 4]):
        return -1
    a, b = 0, n - 1
    while b - a > 1:
        mid = (a + b) // 2
        if table[mid, 0, 4] <= rho:
            a = mid
        else:
            b = mid
    return a


@_jit
def _basis(t, h):
    """Cubic Hermite basis at ``t`` for a cell of width ``h``: values, first and second
    derivatives (in x units) of the value functions ``v0, v1`` and slope functions ``d0, d1``."""
    t2 = t * t
    v0, v1 = 2.0 * t2 * t - 3.0 * t2 + 1.0, -2.0 * t2 * t + 3.0 * t2
    d0, d1 = h * (t2 * t - 2.0 * t2 + t), h * (t2 * t - t2)
    v0p, v1p = (6.0 * t2 - 6.0 * t) / h, (6.0 * t - 6.0 * t2) / h
    d0p, d1p = 3.0 * t2 - 4.0 * t + 1.0, 3.0 * t2 - 2.0 * t
    v0pp, v1pp = (12.0 * t - 6.0) / (h * h), (6.0 - 12.0 * t) / (h * h)
    d0pp, d1pp = (6.0 * t - 4.0) / h, (6.0 * t - 2.0) / h
    return v0, v1, d0, d1, v0p, v1p, d0p, d1p, v0pp, v1pp, d0pp, d1pp


@_jit
def _combo(table, i, j, x0, x1, dx0, dx1, y0, y1, dy0, dy1):
    """Sum over the 4 corners of ``f X Y + f_x DX Y + f_y X DY + f_xy DX DY``."""
    acc = 0.0
    for p in range(2):
        xv = x0 if p == 0 else x1
        xd = dx0 if p == 0 else dx1
        for q in range(2):
            yv = y0 if q == 0 else y1
            yd = dy0 if q == 0 else dy1
            nd = table[i + p, j + q]
            acc += nd[0] * xv * yv + nd[1] * xd * yv + nd[2] * xv * yd + nd[3] * xd * yd
    return acc


@_jit
def _cell_coords(table, i, j, rho, t):
    hx = table[i + 1, 0, 4] - table[i, 0, 4]
    hy = table[0, j + 1, 5] - table[0, j, 5]
    return (rho - table[i, 0, 4]) / hx, hx, (t - table[0, j, 5]) / hy, hy


@_jit
def _hermite_line(table, i, j, rho, t):
    """``(f, f_T, f_TT)`` of the interpolant in cell ``(i, j)``."""
    u, hx, w, hy = _cell_coords(table, i, j, rho, t)
    bx = _basis(u, hx)
    by = _basis(w, hy)
    f = _combo(table, i, j, bx[0], bx[1], bx[2], bx[3], by[0], by[1], by[2], by[3])
    ft = _combo(table, i, j, bx[0], bx[1], bx[2], bx[3], by[4], by[5], by[6], by[7])
    ftt = _combo(table, i, j, bx[0], bx[1], bx[2], bx[3], by[8], by[9], by[10], by[11])
    return f, ft, ftt


@_jit
def _hermite(table, i, j, rho, t):
    """``(f, f_rho, f_T, f_rhorho, f_rhoT, f_TT)`` of the interpolant in cell ``(i, j)``."""
    u, hx, w, hy = _cell_coords(table, i, j, rho, t)
    bx = _basis(u, hx)
    by = _basis(w, hy)
    f, ft, ftt = _hermite_line(table, i, j, rho, t)
    fr = _combo(table, i, j, bx[4], bx[5], bx[6], bx[7], by[0], by[1], by[2], by[3])
    frr = _combo(table, i, j, bx[8], bx[9], bx[10], bx[11], by[0], by[1], by[2], by[3])
    frt = _combo(table, i, j, bx[4], bx[5], bx[6], bx[7], by[4], by[5], by[6], by[7])
    return f, fr, ft, frr, frt, ftt


@_jit
def _table_q(row, table, m, i, j, rho, t, mode):
    """Particle ``(eps, C)`` (mode 0) or ``(S, C/T)`` (mode 1) at ``(T, rho)``, cell ``(i, j)``."""
    corr = row[0]
    f, ft, ftt = _hermite_line(table, i, j, rho, t)
    cap = -m * t * ftt - 1.5 * corr
    if mode == 0:
        return m * (f - t * ft) - 1.5 * corr * t, cap
    return -m * ft - corr * (1.5 * math.log(t) - math.log(rho)), cap / t


@_jit
def _node_q(row, table, m, i, j, rho, v0, v1, d0, d1, mode):
    """Particle eps (mode 0) or S (mode 1) at ``(rho, T_j)``: the interpolant on a T node is
    the cubic Hermite in rho of the node values (``v0, v1, d0, d1``: the rho basis)."""
    a, b = table[i, j], table[i + 1, j]
    t = a[5]
    ft = v0 * a[2] + d0 * a[3] + v1 * b[2] + d1 * b[3]
    if mode == 0:
        f = v0 * a[0] + d0 * a[1] + v1 * b[0] + d1 * b[1]
        return m * (f - t * ft) - 1.5 * row[0] * t
    return -m * ft - row[0] * (1.5 * math.log(t) - math.log(rho))


@_jit
def _table_solve(row, table, m, rho, target, mode):
    """``(T, i, j)`` with particle eps (mode 0) or S (mode 1) equal to ``target``; NaN outside."""
    nr, nt = int(row[1]), int(row[2])
    i = _locate(table, nr, rho)
    if i < 0 or not (m > 0.0) or not (rho > 0.0):
        return _NAN, -1, -1
    hx = table[i + 1, 0, 4] - table[i, 0, 4]
    bx = _basis((rho - table[i, 0, 4]) / hx, hx)
    lo, hi = 0, nt - 1
    q_lo = _node_q(row, table, m, i, 0, rho, bx[0], bx[1], bx[2], bx[3], mode)
    q_hi = _node_q(row, table, m, i, nt - 1, rho, bx[0], bx[1], bx[2], bx[3], mode)
    if not (target >= q_lo and target <= q_hi):
        return _NAN, -1, -1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        q = _node_q(row, table, m, i, mid, rho, bx[0], bx[1], bx[2], bx[3], mode)
        if q <= target:
            lo, q_lo = mid, q
        else:
            hi, q_hi = mid, q
    a, b = table[0, lo, 5], table[0, hi, 5]
    t = a + (target - q_lo) / (q_hi - q_lo) * (b - a) if q_hi > q_lo else 0.5 * (a + b)
    if not (t >= a and t <= b):
        t = 0.5 * (a + b)
    for _ in range(_MAX_ITER):
        q, dq = _table_q(row, table, m, i, lo, rho, t, mode)
        g = q - target
        if g == 0.0:
            break
        if g < 0.0:
            a = t
        else:
            b = t
        tn = t - g / dq if dq > 0.0 else _NAN
        if not (tn > a and tn < b):
            tn = 0.5 * (a + b)
        step = tn - t
        t = tn
        if abs(step) <= 1e-14 * t or b - a <= 4e-16 * b:
            break
    return t, i, lo


@_jit
def _table_particle(row, table, m, i, j, rho, t):
    """Particle ``(eps, S, P, C, P_rho, P_T)`` at ``(T, rho)`` in cell ``(i, j)``."""
    corr = row[0]
    f, fr, ft, frr, frt, ftt = _hermite(table, i, j, rho, t)
    eps = m * (f - t * ft) - 1.5 * corr * t
    s = -m * ft - corr * (1.5 * math.log(t) - math.log(rho))
    p = rho * rho * fr - corr * rho * t / m
    cap = -m * t * ftt - 1.5 * corr
    p_rho = 2.0 * rho * fr + rho * rho * frr - corr * t / m
    p_t = rho * rho * frt - corr * rho / m
    return eps, s, p, cap, p_rho, p_t


@_jit
def _table_state(row, table, m, eps, rho):
    """``(T, S, P, C, P_rho, P_T)`` from ``(eps, rho)``; NaN outside the table."""
    t, i, j = _table_solve(row, table, m, rho, eps, 0)
    if i < 0:
        return _NAN, _NAN, _NAN, _NAN, _NAN, _NAN
    _, s, p, cap, p_rho, p_t = _table_particle(row, table, m, i, j, rho, t)
    return t, s, p, cap, p_rho, p_t


# -------------------------------------------------------------------------------- dispatch
# Two sets of the same dispatch: ``eos_*`` (every kind) and ``closed_*`` (the closed-form kinds
# only; the table kind gives NaN there). A kernel that serves only closed-form laws calls the
# ``closed_*`` functions, so that it does not compile the table branch (inlined: several
# seconds of compile per kernel); the operations of a closed-form law are the same in both,
# so are the bits. Kernels choose the set with :func:`any_table` (a closure constant of a
# specialised kernel, :mod:`dissipy.kernels`).
def any_table(kind):
    """Whether any of the equations of state ``kind`` (ids) is a table (``KIND_TABLE``)."""
    if isinstance(kind, np.ndarray):
        return bool((kind == KIND_TABLE).any())
    return int(kind) == KIND_TABLE


@_jit_inline
def closed_state(kind, row, table, m, eps, rho):
    """:func:`eos_state` of the closed-form kinds (NaN for the table kind)."""
    if kind >= 0 and kind < KIND_TABLE:
        t, p, cap, _, _ = _separable_state(row, m, eps, rho)
        return t, p, cap
    return _NAN, _NAN, _NAN


@_jit_inline
def closed_entropy(kind, row, table, m, eps, rho):
    """:func:`eos_entropy` of the closed-form kinds (NaN for the table kind)."""
    if kind >= 0 and kind < KIND_TABLE:
        t = _separable_state(row, m, eps, rho)[0]
        if not (t > 0.0):
            return _NAN
        return (m * row[1] - 1.5 * row[0]) * math.log(t) + _separable_phi(row, m, rho)
    return _NAN


@_jit_inline
def closed_energy(kind, row, table, m, s, rho):
    """:func:`eos_energy` of the closed-form kinds (NaN for the table kind)."""
    if kind >= 0 and kind < KIND_TABLE:
        return _separable_energy(row, m, s, rho)
    return _NAN


@_jit_inline
def eos_state(kind, row, table, m, eps, rho):
    """``(T, P, C)``: temperature [energy], pressure, heat capacity ``d eps/dT|_rho`` [k_B]."""
    if kind == KIND_TABLE:
        t, _, p, cap, _, _ = _table_state(row, table, m, eps, rho)
        return t, p, cap
    return closed_state(kind, row, table, m, eps, rho)


@_jit_inline
def eos_entropy(kind, row, table, m, eps, rho):
    """``S(eps, rho)`` [k_B] (the additive constant is fixed per kind, see the module docstring)."""
    if kind == KIND_TABLE:
        return _table_state(row, table, m, eps, rho)[1]
    return closed_entropy(kind, row, table, m, eps, rho)


@_jit_inline
def eos_energy(kind, row, table, m, s, rho):
    """``eps(S, rho)`` [energy]: the isentropic update of the internal energy."""
    if kind == KIND_TABLE:
        t, i, j = _table_solve(row, table, m, rho, s, 1)
        if i < 0:
            return _NAN
        # Legendre form eps = F_p(T) + T S: stationary in T, so the inversion error of T
        # enters only at second order and eps(S, rho) is smooth to round-off
        f = _hermite_line(table, i, j, rho, t)[0]
        corr = row[0]
        return m * f - 1.5 * corr * t + corr * t * (1.5 * math.log(t) - math.log(rho)) + t * s
    return closed_energy(kind, row, table, m, s, rho)


@_jit_inline
def eos_sound_speed(kind, row, table, m, eps, rho):
    """Particle adiabatic sound speed ``sqrt(P_rho + P_T^2 T m / (rho^2 C))``, NaN if negative."""
    if kind == KIND_TABLE:
        t, _, _, cap, p_rho, p_t = _table_state(row, table, m, eps, rho)
    elif kind >= 0 and kind < KIND_TABLE:
        t, _, cap, p_rho, p_t = _separable_state(row, m, eps, rho)
    else:
        return _NAN
    if not (cap > 0.0):
        return _NAN
    c2 = p_rho + p_t * p_t * t * m / (rho * rho * cap)
    if not (c2 >= 0.0):
        return _NAN
    return math.sqrt(c2)


@_jit_inline
def eos_linear_energy(kind, row, table, m, rho):
    """``(eps_c, C)`` with ``eps = eps_c + C T`` exactly at fixed ``rho`` (the separable
    kinds: ``eps_c = m e_c(rho)``, ``C = m c_v - 1.5 corr``); ``(NaN, NaN)`` for the table
    kind or an invalid ``rho``. Lets the fluctuation/dissipation sweep, where densities are
    fixed, evaluate ``T_i = (eps_i - eps_c,i)/C_i`` without the cold curve at every pair."""
    if kind >= 0 and kind < KIND_TABLE and rho > 0.0 and m > 0.0:
        cap = m * row[1] - 1.5 * row[0]
        if cap > 0.0:
            return m * _cold(row, rho)[0], cap
    return _NAN, _NAN
