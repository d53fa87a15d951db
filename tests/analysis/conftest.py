"""Series of systems with known Lyapunov exponents, as fixtures for the analysis tests."""

import numpy as np
import pytest

from labgyro.bench.rosenstein import lorenz_signal


@pytest.fixture(scope="session")
def logistic_series() -> np.ndarray:
    """3000 iterates of x[n+1] = 4 x[n] (1 - x[n]): exponent ln 2 per iteration."""
    count, start = 3000, 0.1234
    x = np.empty(count)
    x[0] = start
    for n in range(1, count):
        x[n] = 4.0 * x[n - 1] * (1.0 - x[n - 1])
    return x


@pytest.fixture(scope="session")
def henon_series() -> np.ndarray:
    """3000 x of x[n+1] = 1 - 1.4 x[n]^2 + y[n], y[n+1] = 0.3 x[n], after 1000 iterations."""
    count, transient = 3000, 1000
    x, y = 0.1, 0.0
    series = np.empty(transient + count)
    for n in range(transient + count):
        x, y = 1.0 - 1.4 * x * x + y, 0.3 * x
        series[n] = x
    return series[transient:]


@pytest.fixture(scope="session")
def lorenz_series() -> np.ndarray:
    """x(t) of the Lorenz system (10, 28, 8/3): 30000 samples 0.01 s apart after 20 s."""
    return lorenz_signal(30_000, 0.01)


@pytest.fixture(scope="session")
def damped_oscillation():
    """x(t) of a damped linear oscillator; see ``_damped_oscillation``."""
    return _damped_oscillation


def _damped_oscillation(
    natural: float, zeta: float, rate: float, duration: float, phase: float = 0.0
) -> np.ndarray:
    """x(t) of x'' + 2 zeta w0 x' + w0^2 x = 0 (w0 = ``natural`` rad/s), unit initial amplitude.

    The envelope is exp(-zeta w0 t); a negative ``zeta`` gives a growing oscillation.
    Sampled at ``rate`` Hz for ``duration`` s.
    """
    t = np.arange(round(duration * rate)) / rate
    damped = natural * np.sqrt(1.0 - zeta**2)
    return np.exp(-zeta * natural * t) * np.cos(damped * t + phase)
