"""Stability of the ring SDE: exact mean-square growth, per scheme and step, and Lyapunov exponents.

- Mean square, exact: E[X X^T] grows like exp(lambda t) with lambda the largest real
  part of the eigenvalues of A (x) I + I (x) A + B (x) B (Ito drift A; constant
  coefficients: after the rate has settled).
- Mean square of a scheme at a step h: one step maps E[X X^T] by E[S (x) S] with
  S = C0 + a C1 + b C2 (see :mod:`labgyro.stochastic.schemes`); its spectral radius rho
  gives the growth rate log(rho) / h, which tells what a scheme would conclude.
- Almost sure: the top Lyapunov exponent lim log|X(t)| / t, estimated from renormalised
  sample paths in the energy norm, after a transient, with a confidence interval over
  independent paths.

All rates are in 1/s. For second moments the rate is that of E|X|^2, twice the rate of
an amplitude; the Lyapunov exponent is the rate of the amplitude |X|.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from labgyro.errors import InputError
from labgyro.stochastic.model import RingSDE
from labgyro.stochastic.moments import batched_kron, moment_operator
from labgyro.stochastic.schemes import Scheme, stencils
from labgyro.stochastic.simulate import simulate
from labgyro.validation import require_choice, require_non_negative, require_positive


def mean_square_growth_rate(sde: RingSDE, time: float | None = None) -> np.ndarray:
    """Exact growth rate of E[X X^T] with the coefficients at ``time`` (default: settled), (P,)."""
    at = _settled_time(sde) if time is None else require_non_negative("time", time, "s")
    operator = moment_operator(sde.drift(at), sde.diffusion(at))
    return np.max(np.linalg.eigvals(operator).real, axis=-1)


def scheme_mean_square_growth_rate(
    sde: RingSDE, scheme: Scheme | str, dt: float, time: float | None = None
) -> np.ndarray:
    """Growth rate of E[X X^T] under ``scheme`` at step ``dt`` (s): log(rho(E[S (x) S])) / dt."""
    scheme = require_choice(Scheme, scheme, "scheme")
    dt = require_positive("time step", dt, "s")
    at = _settled_time(sde) if time is None else require_non_negative("time", time, "s")
    stacked = stencils(sde, scheme, np.array([at]), dt)[0]  # (P, rows, 4)
    c0, c1 = stacked[:, 0:4], stacked[:, 4:8]
    c2 = stacked[:, 8:12] if scheme is not Scheme.EULER else np.zeros_like(c0)
    m = _noise_moments(sde, scheme, dt)
    products = [
        (1.0, c0, c0),
        (m["a"], c0, c1),
        (m["a"], c1, c0),
        (m["b"], c0, c2),
        (m["b"], c2, c0),
        (m["aa"], c1, c1),
        (m["ab"], c1, c2),
        (m["ab"], c2, c1),
        (m["bb"], c2, c2),
    ]
    one_step = sum(
        np.reshape(weight, (-1, 1, 1)) * batched_kron(left, right)
        for weight, left, right in products
    )
    radius = np.max(np.abs(np.linalg.eigvals(one_step)), axis=-1)
    with np.errstate(divide="ignore"):
        return np.log(radius) / dt


@dataclass(frozen=True)
class LyapunovEstimate:
    """Top Lyapunov exponents of the amplitude, 1/s.

    Attributes:
        exponents: per parameter set and path, shape (P, N).
        mean: mean over paths, shape (P,).
        interval: 95 % confidence interval of the mean (t distribution), shape (P, 2).
        transient: time discarded at the start, s. duration: total simulated time, s.
        scheme, dt: how the paths were integrated.
    """

    exponents: np.ndarray
    mean: np.ndarray
    interval: np.ndarray
    transient: float
    duration: float
    scheme: Scheme
    dt: float


def lyapunov_exponent(
    sde: RingSDE,
    *,
    duration: float,
    steps: int,
    paths: int = 16,
    transient: float = 0.0,
    seed: int = 0,
    scheme: Scheme | str = Scheme.EXPONENTIAL,
    initial_state: tuple[float, float, float, float] = (1e-5, 0.0, 0.0, 0.0),
) -> LyapunovEstimate:
    """Estimate the top Lyapunov exponent from ``paths`` renormalised sample paths.

    The exponent of a path is (log N(T) - log N(t0)) / (T - t0) with N the energy norm
    sqrt(w0^2 |q|^2 + |q'|^2), which weighs displacement and velocity alike, and
    t0 = ``transient`` (at least the time the rate profile takes to settle).
    """
    if not (isinstance(paths, int) and paths >= 2):
        raise InputError(f"number of paths {paths!r} must be an integer >= 2 for an interval")
    transient = require_non_negative("transient", transient, "s")
    start = max(transient, min(sde.profile.settled_after, duration))
    if not start < duration:
        raise InputError(
            f"the transient {start:g} s leaves nothing of the {duration:g} s simulated; "
            "simulate longer or discard less"
        )
    result = simulate(
        sde,
        scheme=scheme,
        duration=duration,
        steps=steps,
        paths=paths,
        seed=seed,
        initial_state=initial_state,
        records=max(2, min(steps, 1000)),
        keep="summary",
        renormalize=True,
    )
    index = int(np.searchsorted(result.times, start))
    elapsed = result.times[-1] - result.times[index]
    exponents = (result.log_energy_norm[..., -1] - result.log_energy_norm[..., index]) / elapsed
    mean = exponents.mean(axis=-1)
    half = stats.t.ppf(0.975, paths - 1) * exponents.std(axis=-1, ddof=1) / math.sqrt(paths)
    return LyapunovEstimate(
        exponents=exponents,
        mean=mean,
        interval=np.stack([mean - half, mean + half], axis=-1),
        transient=float(result.times[index]),
        duration=duration,
        scheme=result.scheme,
        dt=result.dt,
    )


def _noise_moments(sde: RingSDE, scheme: Scheme, dt: float) -> dict[str, np.ndarray]:
    """E[a], E[b], E[a^2], E[a b], E[b^2] of the scheme's noise scalars for dW ~ N(0, dt)."""
    ones = np.ones(sde.size)
    if scheme is Scheme.EULER:
        return {"a": 0 * ones, "b": 0 * ones, "aa": dt * ones, "ab": 0 * ones, "bb": 0 * ones}
    if scheme is Scheme.MILSTEIN:  # a = dW, b = dW^2
        return {
            "a": 0 * ones,
            "b": dt * ones,
            "aa": dt * ones,
            "ab": 0 * ones,
            "bb": 3 * dt**2 * ones,
        }
    theta = sde.noise_rotation_rate
    # a = sin(theta dW)/theta, b = (1 - cos(theta dW))/theta^2; E cos(k theta dW) = exp(-k^2 x / 2)
    x = theta**2 * dt
    safe = np.where(theta > 0, theta, 1.0)
    e1, e2 = np.exp(-x / 2), np.exp(-2 * x)
    aa = np.where(theta > 0, (1 - e2) / (2 * safe**2), dt)
    b = np.where(theta > 0, (1 - e1) / safe**2, dt / 2)
    bb = np.where(theta > 0, (1 - 2 * e1 + (1 + e2) / 2) / safe**4, 3 * dt**2 / 4)
    return {"a": 0 * ones, "b": b, "aa": aa, "ab": 0 * ones, "bb": bb}


def _settled_time(sde: RingSDE) -> float:
    settled = sde.profile.settled_after
    if not math.isfinite(settled):
        raise InputError(
            "the rate profile never settles; give the time at which to take the coefficients"
        )
    return settled
