"""The MATLAB loop of Appendix B.2, ported line by line to Python (one path).

Kept as the thesis wrote it, matrices rebuilt at every step, for two uses: the baseline
of ``labgyro bench sde``, and an independent transcription that the batched integrators
are checked against (tests/stochastic/test_schemes.py).
"""

import math

import numpy as np

from labgyro.ring import RingConstants


def thesis_loop(
    constants: RingConstants,
    scheme: str,
    zeta: float,
    intensity: float,
    duration: float,
    increments: np.ndarray,
    damping_frequencies: tuple[float, float],
) -> np.ndarray:
    """States [q1, q1', q2, q2'] after each step (len(increments) + 1 rows), m and m/s.

    ``scheme`` is ``milstein`` or ``euler``; the rate ramps to 2 pi rad/s over 5 ms.
    """
    k1, k2, gamma = constants.kappa1, constants.kappa2, constants.gamma
    w01, w02 = damping_frequencies
    steps = len(increments)
    h = duration / steps
    z = np.array([1e-5, 0.0, 0.0, 0.0])
    results = [z]
    for i in range(steps):
        t = i * h
        tf, max_omega = 0.005, 2 * math.pi
        if t <= tf:
            omega = (-2 * max_omega / tf**3) * t**3 + (3 * max_omega / tf**2) * t**2
        else:
            omega = max_omega
        a = np.array(
            [
                [0, 1, 0, 0],
                [-k1 - k2 * omega**2, -2 * zeta * w01, 0, 2 * gamma * omega],
                [0, 0, 0, 1],
                [0, -2 * gamma * omega, -k1 - k2 * omega**2, -2 * zeta * w02],
            ]
        )
        b = np.array(
            [
                [0, 0, 0, 0],
                [-2 * k2 * intensity * omega, 0, 0, 2 * intensity * gamma],
                [0, 0, 0, 0],
                [0, -2 * intensity * gamma, -2 * k2 * intensity * omega, 0],
            ]
        )
        btotal, atotal = b @ z, a @ z
        dw = increments[i]
        z = z + atotal * h + btotal * dw
        if scheme == "milstein":
            z = z + 0.5 * (b @ btotal) * (dw**2 - h)
        results.append(z)
    return np.array(results)
