r"""Generic Euler--Maruyama integrator for Itô stochastic differential equations.

The SDE considered is

.. math::

    \mathrm{d}X_t = b(X_t)\,\mathrm{d}t + \sigma(X_t)\,\mathrm{d}W_t,
    \qquad X_t \in \mathbb{R}^d,

with drift :math:`b:\mathbb{R}^d\to\mathbb{R}^d`, diffusion matrix
:math:`\sigma:\mathbb{R}^d\to\mathbb{R}^{d\times m}` and :math:`W` a standard
:math:`m`-dimensional Brownian motion.  The Euler--Maruyama scheme with time step
:math:`\Delta t` reads

.. math::

    X^{n+1} = X^n + \Delta t\, b(X^n) + \sqrt{\Delta t}\,\sigma(X^n)\, G^n,
    \qquad G^n \sim \mathcal{N}(0, \mathrm{Id}_m) \text{ i.i.d.}

It has strong order 1/2 and weak order 1 for smooth coefficients: for smooth test
functions :math:`\varphi`, :math:`|\mathbb{E}[\varphi(X^{N})] - \mathbb{E}[\varphi(X_T)]|
\le C\,\Delta t` with :math:`N\Delta t = T` [KP92]_, [TT90]_.

Units are whatever the user's drift and diffusion use: if :math:`X` has unit
:math:`[X]` and time :math:`[t]`, then :math:`b` has unit :math:`[X]/[t]` and
:math:`\sigma` has unit :math:`[X]/[t]^{1/2}`.

Random numbers come exclusively from ``numpy.random.Generator(numpy.random.Philox(seed))``
with the ``seed`` passed to :meth:`EulerMaruyama.run`; the global NumPy random state is
never used.

References
----------
.. [KP92] P. E. Kloeden and E. Platen, *Numerical Solution of Stochastic Differential
   Equations*, Springer (1992), Sections 10.2 and 14.1.
.. [TT90] D. Talay and L. Tubaro, "Expansion of the global error for numerical schemes
   solving stochastic differential equations", *Stoch. Anal. Appl.* 8, 483--509 (1990).
.. [Hig01] D. J. Higham, "An algorithmic introduction to numerical simulation of
   stochastic differential equations", *SIAM Review* 43, 525--546 (2001).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import InputError

__all__ = [
    "EulerMaruyama",
    "EulerMaruyamaResult",
    "WeakErrorResult",
    "weak_error_study",
]

ArrayFunction = Callable[[np.ndarray], np.ndarray]


# --------------------------------------------------------------------------- helpers
def _check_positive_real(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{name} must be a positive finite real number, got {value!r}")
    value = float(value)
    if not np.isfinite(value) or value <= 0.0:
        raise InputError(f"{name} must be a positive finite real number, got {value!r}")
    return value


def _check_int(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"{name} must be an integer >= {minimum}, got {value!r}")
    value = int(value)
    if value < minimum:
        raise InputError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return value


_SEED_MAX = 2**32 - 1   # project-wide seed range, as in dissipy.validation.seed


def _check_seed(seed) -> int:
    if seed is None or isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise InputError(
            f"seed must be an integer in [0, {_SEED_MAX}] (explicit random state is "
            f"required; it is passed to numpy.random.Philox), got {seed!r}"
        )
    seed = int(seed)
    if not 0 <= seed <= _SEED_MAX:
        raise InputError(f"seed must be an integer in [0, {_SEED_MAX}], got {seed!r}")
    return seed


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class EulerMaruyamaResult:
    """Output of :meth:`EulerMaruyama.run`.

    Attributes
    ----------
    times : numpy.ndarray, shape (n_records,)
        Times :math:`t_k = k\\,\\text{every}\\,\\Delta t` at which ``observe`` was
        evaluated, ``k = 0, 1, ...`` while ``k * every <= n_steps`` (the initial state is
        always recorded).  Empty when no observable was given.
    x : numpy.ndarray, shape (n_realisations, d)
        States after the last step, :math:`X^{N}` with ``N = n_steps``.
    observed : numpy.ndarray or None
        ``observe(X^{k every})`` stacked over records: shape ``(n_records, n_realisations)``
        for a scalar observable, ``(n_records, n_realisations, k)`` for a vector one;
        ``None`` when no observable was given.
    timestep : float
        The time step :math:`\\Delta t`.
    n_steps : int
        Number of steps taken.
    seed : int
        Seed that generated the noise (the run is reproducible from it).
    """

    times: np.ndarray
    x: np.ndarray
    observed: np.ndarray | None
    timestep: float
    n_steps: int
    seed: int

    @property
    def n_realisations(self) -> int:
        """Number of independent realisations."""
        return int(self.x.shape[0])

    @property
    def t_final(self) -> float:
        """Final time :math:`N\\Delta t`."""
        return self.n_steps * self.timestep

    def mean(self) -> tuple[np.ndarray, np.ndarray]:
        """Average over realisations with its standard error.

        For samples :math:`y_1, \\dots, y_n` (independent realisations) returns
        :math:`\\bar y = n^{-1}\\sum_i y_i` and the standard error
        :math:`s/\\sqrt{n}` with :math:`s^2 = (n-1)^{-1}\\sum_i (y_i - \\bar y)^2`.

        The average is taken over ``observed`` when an observable was recorded (result
        shape ``(n_records,)`` or ``(n_records, k)``), otherwise over the final states
        ``x`` (result shape ``(d,)``).  With a single realisation the standard error is
        ``nan``.

        Returns
        -------
        mean, stderr : numpy.ndarray
            Same shape.
        """
        if self.observed is not None:
            data, axis = self.observed, 1
        else:
            data, axis = self.x, 0
        n = data.shape[axis]
        mean = data.mean(axis=axis)
        if n < 2:
            return mean, np.full_like(mean, np.nan, dtype=float)
        stderr = data.std(axis=axis, ddof=1) / np.sqrt(n)
        return mean, stderr


# --------------------------------------------------------------------------- integrator
class EulerMaruyama:
    r"""Euler--Maruyama scheme for :math:`\mathrm{d}X = b(X)\mathrm{d}t + \sigma(X)\mathrm{d}W`.

    One step is

    .. math::

        X^{n+1} = X^n + \Delta t\, b(X^n) + \sqrt{\Delta t}\,\sigma(X^n) G^n,
        \qquad G^n \sim \mathcal{N}(0, \mathrm{Id}_m),

    applied simultaneously to ``n`` independent realisations (rows of a ``(n, d)``
    array), each with its own independent Gaussian vectors.

    Parameters
    ----------
    drift : callable
        ``drift(x)`` with ``x`` of shape ``(n, d)`` returns :math:`b(x)` of shape
        ``(n, d)`` (vectorised over realisations; must not modify ``x``).
        Unit: :math:`[X]/[t]`.
    diffusion : callable
        ``diffusion(x)`` returns either the full matrices :math:`\sigma(x)` of shape
        ``(n, d, m)`` or, for diagonal noise, their diagonals of shape ``(n, d)``
        (then ``m = d`` and component ``i`` is driven by its own Brownian motion
        :math:`W^i`).  Unit: :math:`[X]/[t]^{1/2}`.
    timestep : float
        :math:`\Delta t > 0`.
    noise_dim : int, optional
        Dimension ``m`` of the Brownian motion.  If given, the diffusion output is
        checked against it (diagonal output requires ``noise_dim == d``); if omitted,
        ``m`` is inferred from the diffusion output at the first step.

    Notes
    -----
    The output shapes of ``drift`` and ``diffusion`` are checked at every step (a cheap
    attribute comparison) and an :class:`~dissipy.errors.InputError` (a
    :class:`ValueError`) naming the function, the shape returned and the shape expected
    is raised on mismatch.  All input errors are raised as ``InputError``.

    Examples
    --------
    Ornstein--Uhlenbeck process :math:`\mathrm{d}X = -\theta X\mathrm{d}t + s\,\mathrm{d}W`:

    >>> import numpy as np
    >>> theta, s = 1.0, 0.5
    >>> em = EulerMaruyama(lambda x: -theta * x, lambda x: np.full_like(x, s), 0.01)
    >>> res = em.run(np.zeros(1), n_steps=100, seed=1, n_realisations=1000)
    >>> res.x.shape
    (1000, 1)
    """

    def __init__(self, drift: ArrayFunction, diffusion: ArrayFunction, timestep: float,
                 noise_dim: int | None = None):
        if not callable(drift):
            raise InputError(f"drift must be callable x -> (n, d) array, got {drift!r}")
        if not callable(diffusion):
            raise InputError(
                f"diffusion must be callable x -> (n, d, m) or (n, d) array, got {diffusion!r}"
            )
        self.drift = drift
        self.diffusion = diffusion
        self.timestep = _check_positive_real("timestep", timestep)
        self.noise_dim = None if noise_dim is None else _check_int("noise_dim", noise_dim, 1)

    def __repr__(self) -> str:
        return (f"EulerMaruyama(drift={self.drift!r}, diffusion={self.diffusion!r}, "
                f"timestep={self.timestep!r}, noise_dim={self.noise_dim!r})")

    # ---------------------------------------------------------------- checked calls
    def _eval_drift(self, x: np.ndarray) -> np.ndarray:
        b = np.asarray(self.drift(x), dtype=float)
        if b.shape != x.shape:
            raise InputError(
                f"drift(x) returned an array of shape {b.shape} for x of shape {x.shape}; "
                f"expected shape {x.shape} (n_realisations, d)"
            )
        return b

    def _eval_diffusion(self, x: np.ndarray) -> tuple[np.ndarray, bool]:
        """Return (sigma, diagonal) with shapes checked against x and noise_dim."""
        sig = np.asarray(self.diffusion(x), dtype=float)
        n, d = x.shape
        if sig.shape == (n, d):
            if self.noise_dim is not None and self.noise_dim != d:
                raise InputError(
                    f"diffusion(x) returned diagonal noise of shape {sig.shape} (which "
                    f"implies noise_dim = d = {d}) but noise_dim={self.noise_dim}; return "
                    f"shape ({n}, {d}, {self.noise_dim}) instead"
                )
            return sig, True
        if sig.ndim == 3 and sig.shape[:2] == (n, d):
            if self.noise_dim is not None and sig.shape[2] != self.noise_dim:
                raise InputError(
                    f"diffusion(x) returned shape {sig.shape}, i.e. noise dimension "
                    f"{sig.shape[2]}, but noise_dim={self.noise_dim}; expected shape "
                    f"({n}, {d}, {self.noise_dim})"
                )
            return sig, False
        m = "m" if self.noise_dim is None else str(self.noise_dim)
        raise InputError(
            f"diffusion(x) returned an array of shape {sig.shape} for x of shape {x.shape}; "
            f"expected ({n}, {d}, {m}) (full matrix) or ({n}, {d}) (diagonal noise)"
        )

    def _observe(self, observe: ArrayFunction, x: np.ndarray, expected: tuple | None):
        y = np.asarray(observe(x), dtype=float)
        n = x.shape[0]
        if y.ndim not in (1, 2) or y.shape[0] != n:
            raise InputError(
                f"observe(x) returned an array of shape {y.shape} for {n} realisations; "
                f"expected shape ({n},) or ({n}, k)"
            )
        if expected is not None and y.shape != expected:
            raise InputError(
                f"observe(x) changed its output shape from {expected} to {y.shape} during "
                f"the run; it must return a fixed shape"
            )
        return y.copy()

    # ---------------------------------------------------------------- stepping
    def step(self, x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        r"""Return one Euler--Maruyama step :math:`X^{n+1}` from ``x`` (shape ``(n, d)``).

        ``rng`` supplies the Gaussian vectors :math:`G^n`; ``x`` is not modified.
        """
        dt = self.timestep
        b = self._eval_drift(x)
        sig, diagonal = self._eval_diffusion(x)
        if diagonal:
            g = rng.standard_normal(x.shape)
            noise = sig * g
        else:
            g = rng.standard_normal((x.shape[0], sig.shape[2]))
            noise = np.einsum("ndm,nm->nd", sig, g)
        return x + dt * b + np.sqrt(dt) * noise

    def run(self, x0, n_steps: int, seed: int, n_realisations: int | None = None,
            observe: ArrayFunction | None = None, every: int = 1) -> EulerMaruyamaResult:
        r"""Integrate ``n_steps`` steps for independent realisations.

        Parameters
        ----------
        x0 : array_like, shape (d,) or (n, d)
            Initial condition.  A ``(d,)`` vector is broadcast to ``n_realisations``
            identical rows (default 1 row); a ``(n, d)`` array gives one initial
            state per realisation (then ``n_realisations`` must be omitted or equal
            ``n``).
        n_steps : int
            Number of steps :math:`N \ge 0`; the final time is :math:`N\Delta t`.
        seed : int
            Integer in ``[0, 2**32)`` seeding
            ``numpy.random.Generator(numpy.random.Philox(seed))``.  Required: the same seed
            reproduces the run bit for bit.
        n_realisations : int, optional
            Number of independent realisations ``n``.
        observe : callable, optional
            ``observe(x)`` with ``x`` of shape ``(n, d)`` returns shape ``(n,)`` or
            ``(n, k)``; evaluated at steps ``0, every, 2 every, ... <= n_steps``.
        every : int, default 1
            Recording interval in steps.

        Returns
        -------
        EulerMaruyamaResult
        """
        seed = _check_seed(seed)
        n_steps = _check_int("n_steps", n_steps, 0)
        every = _check_int("every", every, 1)
        if observe is not None and not callable(observe):
            raise InputError(f"observe must be None or a callable x -> (n,) or (n, k), "
                             f"got {observe!r}")

        x0 = np.asarray(x0, dtype=float)
        if x0.ndim == 1:
            if x0.shape[0] == 0:
                raise InputError("x0 must have at least one component, got shape (0,)")
            n = 1 if n_realisations is None else _check_int("n_realisations", n_realisations, 1)
            x = np.broadcast_to(x0, (n, x0.shape[0])).copy()
        elif x0.ndim == 2:
            if x0.shape[0] == 0 or x0.shape[1] == 0:
                raise InputError(f"x0 must have shape (n, d) with n, d >= 1, got {x0.shape}")
            if n_realisations is not None:
                n_req = _check_int("n_realisations", n_realisations, 1)
                if n_req != x0.shape[0]:
                    raise InputError(
                        f"n_realisations={n_realisations} does not match x0 of shape "
                        f"{x0.shape}; omit n_realisations or pass x0 of shape (d,)"
                    )
            x = x0.copy()
        else:
            raise InputError(f"x0 must have shape (d,) or (n, d), got shape {x0.shape}")
        if not np.all(np.isfinite(x)):
            raise InputError("x0 must contain only finite values")

        rng = np.random.Generator(np.random.Philox(seed))
        records = []
        rec_steps = []
        shape = None
        if observe is not None:
            y = self._observe(observe, x, None)
            shape = y.shape
            records.append(y)
            rec_steps.append(0)
        for k in range(1, n_steps + 1):
            x = self.step(x, rng)
            if observe is not None and k % every == 0:
                records.append(self._observe(observe, x, shape))
                rec_steps.append(k)

        times = np.asarray(rec_steps, dtype=float) * self.timestep
        observed = np.stack(records) if observe is not None else None
        return EulerMaruyamaResult(times=times, x=x, observed=observed,
                                   timestep=self.timestep, n_steps=n_steps, seed=seed)


# --------------------------------------------------------------------------- weak error
@dataclass(frozen=True)
class WeakErrorResult:
    r"""Output of :func:`weak_error_study`.

    Attributes
    ----------
    timesteps : numpy.ndarray
        The time steps :math:`\Delta t_j` (as given).
    estimates : numpy.ndarray
        Monte Carlo estimates of :math:`\mathbb{E}[\varphi(X^{N_j})]`, :math:`N_j\Delta t_j = T`.
    stderr : numpy.ndarray
        Standard errors of ``estimates`` (statistical error only).
    errors : numpy.ndarray
        :math:`e_j = |\text{estimate}_j - \mathbb{E}[\varphi(X_T)]|`.
    order : float
        Least-squares slope :math:`p` of :math:`\log e_j` against :math:`\log \Delta t_j`.
    prefactor : float
        :math:`C` in the fit :math:`e \approx C\,\Delta t^p`.
    """

    timesteps: np.ndarray
    estimates: np.ndarray
    stderr: np.ndarray
    errors: np.ndarray
    order: float
    prefactor: float


def weak_error_study(make_sde: Callable, phi: ArrayFunction, exact_mean: float,
                     timesteps, t_final: float, n_realisations: int,
                     seed: int) -> WeakErrorResult:
    r"""Measure the weak error of Euler--Maruyama at several time steps and fit its order.

    For each :math:`\Delta t_j` the scheme is run :math:`N_j = T/\Delta t_j` steps for
    ``n_realisations`` independent realisations, and

    .. math::

        e_j = \Big| \frac{1}{n}\sum_{i=1}^{n} \varphi\big(X^{N_j}_{(i)}\big)
              - \mathbb{E}[\varphi(X_T)] \Big|

    is recorded.  The order :math:`p` is the least-squares slope of
    :math:`\log e_j = \log C + p \log \Delta t_j`; Euler--Maruyama has weak order
    :math:`p = 1` [TT90]_.  The measured error contains the Monte Carlo error (reported
    in ``stderr``), so ``n_realisations`` must be large enough that ``stderr`` is small
    compared with the bias at the smallest time step.

    Parameters
    ----------
    make_sde : callable
        ``make_sde(timestep)`` returns a tuple ``(integrator, x0)`` where
        ``integrator`` is an :class:`EulerMaruyama` with that time step and ``x0`` is
        the initial condition accepted by :meth:`EulerMaruyama.run` (shape ``(d,)``, or
        ``(n_realisations, d)``).
    phi : callable
        Test function, ``phi(x)`` with ``x`` of shape ``(n, d)`` returns shape ``(n,)``.
    exact_mean : float
        Exact value :math:`\mathbb{E}[\varphi(X_T)]`.
    timesteps : sequence of float
        At least two distinct positive time steps, each dividing ``t_final`` (to
        relative precision 1e-9).
    t_final : float
        Final time :math:`T > 0`.
    n_realisations : int
        Realisations per time step.
    seed : int
        Master seed in ``[0, 2**32)``; the run with the ``j``-th time step uses the
        32-bit seed ``numpy.random.SeedSequence([seed, j]).generate_state(1)[0]``, so runs
        are independent and reproducible.

    Returns
    -------
    WeakErrorResult
    """
    seed = _check_seed(seed)
    t_final = _check_positive_real("t_final", t_final)
    n_realisations = _check_int("n_realisations", n_realisations, 2)
    if not callable(make_sde):
        raise InputError(f"make_sde must be callable timestep -> (EulerMaruyama, x0), "
                         f"got {make_sde!r}")
    if not callable(phi):
        raise InputError(f"phi must be callable x -> (n,) array, got {phi!r}")
    if isinstance(exact_mean, bool) or not isinstance(exact_mean, numbers.Real) \
            or not np.isfinite(exact_mean):
        raise InputError(f"exact_mean must be a finite real number, got {exact_mean!r}")
    dts = np.asarray(timesteps, dtype=float)
    if dts.ndim != 1 or dts.size < 2:
        raise InputError(
            f"timesteps must be a 1-d sequence of at least 2 values, got {timesteps!r}"
        )
    if not np.all(np.isfinite(dts)) or np.any(dts <= 0):
        raise InputError(f"timesteps must all be positive and finite, got {timesteps!r}")
    if np.unique(dts).size < 2:
        raise InputError(f"timesteps must contain at least 2 distinct values, got {timesteps!r}")

    estimates = np.empty(dts.size)
    stderr = np.empty(dts.size)
    for j, dt in enumerate(dts):
        ratio = t_final / dt
        n_steps = int(round(ratio))
        if n_steps < 1 or abs(ratio - n_steps) > 1e-9 * max(1.0, ratio):
            raise InputError(
                f"timesteps[{j}]={dt!r} does not divide t_final={t_final!r} "
                f"(t_final/timestep = {ratio!r}); choose timesteps with integer t_final/timestep"
            )
        made = make_sde(float(dt))
        if not (isinstance(made, tuple) and len(made) == 2 and isinstance(made[0], EulerMaruyama)):
            raise InputError(
                f"make_sde({dt!r}) must return a tuple (EulerMaruyama, x0), got {made!r}"
            )
        integrator, x0 = made
        if not np.isclose(integrator.timestep, dt, rtol=1e-12, atol=0.0):
            raise InputError(
                f"make_sde({dt!r}) returned an integrator with timestep "
                f"{integrator.timestep!r}; it must use the timestep it is given"
            )
        run_seed = int(np.random.SeedSequence([seed, j]).generate_state(1, np.uint32)[0])
        res = integrator.run(x0, n_steps, seed=run_seed, n_realisations=n_realisations)
        values = np.asarray(phi(res.x), dtype=float)
        if values.shape != (res.n_realisations,):
            raise InputError(
                f"phi(x) returned shape {values.shape}; expected ({res.n_realisations},)"
            )
        estimates[j] = values.mean()
        stderr[j] = values.std(ddof=1) / np.sqrt(values.size)

    errors = np.abs(estimates - float(exact_mean))
    if np.any(errors == 0.0):
        raise InputError("a weak error is exactly zero, so the log-log fit is undefined; "
                         f"errors = {errors!r}")
    slope, intercept = np.polyfit(np.log(dts), np.log(errors), 1)
    return WeakErrorResult(timesteps=dts, estimates=estimates, stderr=stderr, errors=errors,
                           order=float(slope), prefactor=float(np.exp(intercept)))
