"""The forced ring's steps under a changing rate, compiled (numba): what the shaker costs.

:meth:`labgyro.stochastic.forced.ForcedRing.propagate` uses :func:`propagate_varying`
when numba is installed and the rate changes from step to step; the simulated world takes
its blocks of steps and probe samples in one call of :func:`propagate_sampled`. Both
compute the exact step of :func:`labgyro.stochastic.forced.step_flow` (the balanced
Taylor series to half a unit roundoff, doubled where the norm is above 0.25) one step at
a time and apply it at once, so no (T, 4, 4) arrays are formed and the recurrence runs
in order. They agree with the numpy steps to 1e-12 of the states' range, not bit for
bit: the sums are grouped differently.
"""

import math

import numba
import numpy as np

from labgyro.stochastic.forced import _TAYLOR_NORM, _TAYLOR_TOLERANCE

#: 1 / j! for j = 0 .. 39 (the series of a norm <= 0.25 stops long before).
_INVERSE_FACTORIALS = np.array([1.0 / math.factorial(j) for j in range(40)])
#: The series of a norm x stops at the first order m >= 1 with x <= _LAST_ORDER_NORM[m], that
#: is x^(m + 1) <= m! * _TAYLOR_TOLERANCE: the first neglected term below the tolerance.
_LAST_ORDER_NORM = np.array(
    [0.0] + [(math.factorial(m) * _TAYLOR_TOLERANCE) ** (1.0 / (m + 1)) for m in range(1, 39)]
)
#: Floating-point contraction to fused multiply-adds, nothing else of fastmath.
_CONTRACT = set()


@numba.njit(cache=True, error_model="numpy")
def _constants(parts, input_matrix, scale, step):
    """The step's constants: S A_n h S^-1 for A0 .. A3 (the balanced drift is linear in
    them), S B h (4, 2) and S^-1 (4,)."""
    balanced = np.empty_like(parts)
    for n in range(4):
        for i in range(4):
            for j in range(4):
                balanced[n, i, j] = scale[i] * parts[n, i, j] * (step / scale[j])
    scaled_input = np.empty((4, 2))
    for i in range(4):
        for c in range(2):
            scaled_input[i, c] = scale[i] * step * input_matrix[i, c]
    return balanced, scaled_input, 1.0 / scale


@numba.njit(cache=True, error_model="numpy", inline="always", fastmath=_CONTRACT)
def _balanced_drift(balanced_parts, rate, derivative, balanced):
    """balanced = S A h S^-1 for A = A0 + r A1 + r^2 A2 + r' A3; returns its 1-norm."""
    p, squared = balanced_parts, rate * rate
    norm = 0.0
    for j in range(4):
        column = 0.0
        for i in range(4):
            a = p[0, i, j] + rate * p[1, i, j] + squared * p[2, i, j] + derivative * p[3, i, j]
            balanced[i, j] = a
            column += abs(a)
        norm = max(norm, column)
    return norm


@numba.njit(cache=True, error_model="numpy", inline="always", fastmath=_CONTRACT)
def _taylor_step(balanced, norm, scaled_input, scale, inverse_scale, x, force, after, out):
    """out = Phi x + Gamma0 F + Gamma1 F' without forming the matrices (norm <= 0.25).

    With X the balanced A h, S the scale and F, F+ the forces (2,) at the step's ends, the
    three series of :func:`~labgyro.stochastic.forced.step_flow` applied to their vectors
    are one: S^-1 sum_k X^k (S x / k! + S B h F / (k + 1)! + S B h (F+ - F) / (k + 2)!),
    summed by Horner's rule to the same order. The vectors are scalars here, so that they
    stay in registers.
    """
    terms = 1
    while norm > _LAST_ORDER_NORM[terms]:
        terms += 1
    b = scaled_input
    f0, f1 = force[0], force[1]
    d0, d1 = after[0] - f0, after[1] - f1
    x0, x1, x2, x3 = scale[0] * x[0], scale[1] * x[1], scale[2] * x[2], scale[3] * x[3]
    p0, q0 = b[0, 0] * f0 + b[0, 1] * f1, b[0, 0] * d0 + b[0, 1] * d1
    p1, q1 = b[1, 0] * f0 + b[1, 1] * f1, b[1, 0] * d0 + b[1, 1] * d1
    p2, q2 = b[2, 0] * f0 + b[2, 1] * f1, b[2, 0] * d0 + b[2, 1] * d1
    p3, q3 = b[3, 0] * f0 + b[3, 1] * f1, b[3, 0] * d0 + b[3, 1] * d1
    m = balanced
    m00, m01, m02, m03 = m[0, 0], m[0, 1], m[0, 2], m[0, 3]
    m10, m11, m12, m13 = m[1, 0], m[1, 1], m[1, 2], m[1, 3]
    m20, m21, m22, m23 = m[2, 0], m[2, 1], m[2, 2], m[2, 3]
    m30, m31, m32, m33 = m[3, 0], m[3, 1], m[3, 2], m[3, 3]
    c = _INVERSE_FACTORIALS
    a, e, g = c[terms], c[terms + 1], c[terms + 2]
    v0, v1 = x0 * a + p0 * e + q0 * g, x1 * a + p1 * e + q1 * g
    v2, v3 = x2 * a + p2 * e + q2 * g, x3 * a + p3 * e + q3 * g
    for order in range(terms - 1, -1, -1):
        a, e, g = c[order], c[order + 1], c[order + 2]
        w0 = (x0 * a + p0 * e + q0 * g) + ((m00 * v0 + m01 * v1) + (m02 * v2 + m03 * v3))
        w1 = (x1 * a + p1 * e + q1 * g) + ((m10 * v0 + m11 * v1) + (m12 * v2 + m13 * v3))
        w2 = (x2 * a + p2 * e + q2 * g) + ((m20 * v0 + m21 * v1) + (m22 * v2 + m23 * v3))
        w3 = (x3 * a + p3 * e + q3 * g) + ((m30 * v0 + m31 * v1) + (m32 * v2 + m33 * v3))
        v0, v1, v2, v3 = w0, w1, w2, w3
    out[0], out[1] = v0 * inverse_scale[0], v1 * inverse_scale[1]
    out[2], out[3] = v2 * inverse_scale[2], v3 * inverse_scale[3]


@numba.njit(cache=True, error_model="numpy")
def _doubled_step(balanced, norm, input_matrix, scale, step, x, force, after, out, work):
    """out = Phi x + Gamma0 F + Gamma1 F' for a norm > 0.25: the series at h / 2^s, doubled.

    F, F+ are ``force`` and ``after`` (2,), the forces at the step's ends; ``work`` is
    scratch of shape (7, 4, 4).
    """
    f0, f1 = force[0], force[1]
    s0, s1 = (after[0] - f0) / step, (after[1] - f1) / step
    doublings = math.ceil(math.log2(norm / _TAYLOR_NORM))
    divisor = 2.0**doublings
    shrink = 1.0 / divisor
    power, product, flow, first, second = work[0], work[1], work[2], work[3], work[4]
    gamma0, gamma1, spare = work[5, :, :2], work[5, :, 2:], work[6, :, :2]
    for i in range(4):
        for j in range(4):
            balanced[i, j] *= shrink
            identity = 1.0 if i == j else 0.0
            power[i, j] = identity
            flow[i, j] = identity
            first[i, j] = identity
            second[i, j] = 0.5 * identity
    norm /= divisor
    order, factorial = 0, 1.0
    while factorial * _TAYLOR_TOLERANCE < norm ** (order + 1) or order < 1:
        order += 1
        factorial *= order
        for i in range(4):
            for j in range(4):
                total = 0.0
                for m in range(4):
                    total += power[i, m] * balanced[m, j]
                product[i, j] = total
        c0 = 1.0 / factorial
        c1 = 1.0 / (factorial * (order + 1))
        c2 = 1.0 / (factorial * (order + 1) * (order + 2))
        for i in range(4):
            for j in range(4):
                p = product[i, j]
                power[i, j] = p
                flow[i, j] += p * c0
                first[i, j] += p * c1
                second[i, j] += p * c2
    h = step / divisor
    for i in range(4):
        for j in range(4):
            unscale = scale[j] / scale[i]
            flow[i, j] *= unscale
            first[i, j] *= unscale
            second[i, j] *= unscale
    for i in range(4):
        for c in range(2):
            g0 = 0.0
            g1 = 0.0
            for m in range(4):
                g0 += first[i, m] * input_matrix[m, c]
                g1 += second[i, m] * input_matrix[m, c]
            gamma0[i, c] = g0 * h
            gamma1[i, c] = g1 * h * h
    for _ in range(doublings):
        for i in range(4):
            for c in range(2):
                g1 = gamma1[i, c] + h * gamma0[i, c]
                g0 = gamma0[i, c]
                for m in range(4):
                    g1 += flow[i, m] * gamma1[m, c]
                    g0 += flow[i, m] * gamma0[m, c]
                spare[i, c] = g1
                product[i, c] = g0
        for i in range(4):
            for c in range(2):
                gamma1[i, c] = spare[i, c]
                gamma0[i, c] = product[i, c]
        for i in range(4):
            for j in range(4):
                total = 0.0
                for m in range(4):
                    total += flow[i, m] * flow[m, j]
                power[i, j] = total
        for i in range(4):
            for j in range(4):
                flow[i, j] = power[i, j]
        h *= 2.0
    for i in range(4):
        total = 0.0
        for m in range(4):
            total += flow[i, m] * x[m]
        total += gamma0[i, 0] * f0 + gamma0[i, 1] * f1
        total += gamma1[i, 0] * s0 + gamma1[i, 1] * s1
        out[i] = total


@numba.njit(cache=True, error_model="numpy")
def propagate_varying(parts, input_matrix, scale, step, state, rates, derivatives, forces):
    """States X_1 .. X_T (T, 4) of X' = A X + B F with A = A0 + r A1 + r^2 A2 + r' A3.

    ``parts`` (4, 4, 4) holds A0 .. A3 (1/s and per rad/s, (rad/s)^2, rad/s^2), ``rates``
    r and ``derivatives`` r' (T,) are at the steps' midpoints, ``forces`` (T + 1, 2) at
    their boundaries (first-order hold), ``scale`` (4,) balances A, ``step`` is h (s).
    """
    out = np.empty((rates.size, 4))
    x = state.copy()
    balanced, work = np.empty((4, 4)), np.empty((7, 4, 4))
    balanced_parts, scaled_input, inverse_scale = _constants(parts, input_matrix, scale, step)
    for k in range(rates.size):
        norm = _balanced_drift(balanced_parts, rates[k], derivatives[k], balanced)
        if norm <= _TAYLOR_NORM:
            _taylor_step(balanced, norm, scaled_input, scale, inverse_scale, x, forces[k],
                         forces[k + 1], out[k])  # fmt: skip
        else:
            _doubled_step(balanced, norm, input_matrix, scale, step, x, forces[k], forces[k + 1],
                          out[k], work)  # fmt: skip
        x = out[k]
    return out


@numba.njit(cache=True, error_model="numpy")
def held_input_midpoints(step_matrix, step_input, half_matrix, half_input, drive, state):
    """Midpoint states (T, n) of x' = F x + g u with u held at ``drive`` over each step.

    ``step_matrix``/``step_input`` advance x by a whole step, ``half_matrix``/``half_input``
    by half of one; ``state`` (n,) is advanced in place to the end of the last step.
    """
    steps, n = drive.size, state.size
    middle = np.empty((steps, n))
    new = np.empty(n)
    for k in range(steps):
        u = drive[k]
        for i in range(n):
            half = half_input[i] * u
            whole = step_input[i] * u
            for m in range(n):
                half += half_matrix[i, m] * state[m]
                whole += step_matrix[i, m] * state[m]
            middle[k, i] = half
            new[i] = whole
        for i in range(n):
            state[i] = new[i]
    return middle


@numba.njit(cache=True, error_model="numpy")
def propagate_sampled(
    parts, input_matrix, scale, step, substeps, state, rates, derivatives, beam_maps,
    beam_drive, beam, drive, force_per_volt, probes, noise, volts,
):  # fmt: skip
    """The probes' volts at every ``substeps``-th step boundary, the ring advanced in place.

    The ring as :func:`propagate_varying` over T = samples * substeps steps from ``state``
    (4,), which ends at X_T, with the forces ``drive`` (T + 1,) V times ``force_per_volt``
    (2,). The rate and its derivative are ``rates`` and ``derivatives`` (T,) plus, where
    ``beam_drive`` (T,) is not empty, the shaker beam's state [fluctuation, derivative]
    at the step midpoints, by :func:`held_input_midpoints` with ``beam_maps`` (whole-step
    and half-step maps) from ``beam`` (2,), advanced in place.

    Sample s is taken at boundary s * substeps (the first at X_0): with
    d = probes[p, 0] q1 + probes[p, 1] q2 the probe's deflection (m), ``volts[s, p]`` =
    (d + probes[p, 3] d^2) probes[p, 2] + probes[p, 4] + noise[p, s] probes[p, 5]: shape
    (2), sensitivity (V/m), non-linearity (1/m), offset (V) and the noise's RMS (V) per
    unit draw ``noise`` (probes, samples). ``volts`` is (samples, probes + 1): the probes,
    then the drive at the sample.
    """
    shaking = beam_drive.size > 0
    if shaking:
        step_matrix, step_input, half_matrix, half_input = beam_maps
        middle = held_input_midpoints(
            step_matrix, step_input, half_matrix, half_input, beam_drive, beam
        )
    x = state.copy()
    new, force, after = np.empty(4), np.empty(2), np.empty(2)
    balanced, work = np.empty((4, 4)), np.empty((7, 4, 4))
    balanced_parts, scaled_input, inverse_scale = _constants(parts, input_matrix, scale, step)
    after[0], after[1] = drive[0] * force_per_volt[0], drive[0] * force_per_volt[1]
    count = probes.shape[0]
    for s in range(volts.shape[0]):
        for p in range(count):
            d = x[0] * probes[p, 0] + x[2] * probes[p, 1]
            sensed = d + probes[p, 3] * (d * d)
            volts[s, p] = sensed * probes[p, 2] + probes[p, 4] + noise[p, s] * probes[p, 5]
        volts[s, count] = drive[s * substeps]
        for k in range(s * substeps, (s + 1) * substeps):
            force[0], force[1] = after[0], after[1]
            after[0], after[1] = drive[k + 1] * force_per_volt[0], drive[k + 1] * force_per_volt[1]
            rate, derivative = rates[k], derivatives[k]
            if shaking:
                rate, derivative = rate + middle[k, 0], derivative + middle[k, 1]
            norm = _balanced_drift(balanced_parts, rate, derivative, balanced)
            if norm <= _TAYLOR_NORM:
                _taylor_step(balanced, norm, scaled_input, scale, inverse_scale, x, force, after,
                             new)  # fmt: skip
            else:
                _doubled_step(balanced, norm, input_matrix, scale, step, x, force, after, new,
                              work)  # fmt: skip
            x[0], x[1], x[2], x[3] = new[0], new[1], new[2], new[3]
    state[0], state[1], state[2], state[3] = x[0], x[1], x[2], x[3]
