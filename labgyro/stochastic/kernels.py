"""Compiled steps of the ring SDE's integrators (numba nopython), random numbers drawn inside.

This module needs numba; :mod:`labgyro.stochastic.engines` imports it only when it is
there and falls back to the numpy steps of :mod:`labgyro.stochastic.simulate` otherwise.

One call of :func:`advance` takes ``count`` steps of every (parameter set, path) from the
stacked step matrices of :func:`labgyro.stochastic.schemes.stencils`:

    X_{n+1} = C0 X_n + a_n C1 X_n + b_n C2 X_n,

with a, b from the Brownian increment dW_n as in :func:`~labgyro.stochastic.schemes.
noise_coefficients` (Euler: a = dW; Milstein: a = dW, b = dW^2; exponential: a =
sin(theta dW) / theta, b = (1 - cos(theta dW)) / theta^2, by a polynomial sine and cosine
that the compiler can vectorise over paths).

The increments come either from a given array of standard normals (the same Brownian
path as the numpy steps take) or from a generator inside the kernel: every path has its
own xoshiro256++ state (Blackman and Vigna 2018), seeded from its own child of
``numpy.random.SeedSequence(seed)``, and turns its 64-bit draws into standard normals by
Doornik's ziggurat (ZIGNOR, 128 layers; Doornik 2005). A path's numbers therefore depend
on its seed and index alone: not on how many paths run with it, how they are cut into
tiles, how many threads run the tiles, or how the run is cut into calls. The arithmetic is
compiled without fast-math, so a vectorised lane and the scalar remainder round alike.
"""

import math
import types

import numba
import numpy as np

#: Paths per tile: one thread advances a tile of paths through all steps of a call.
TILE_PATHS = 256
#: Steps a tile takes between draws of its normals (they stay in the core's cache).
BLOCK_STEPS = 64

EULER, MILSTEIN, EXPONENTIAL = 0, 1, 2

# ---------------------------------------------------------------------------------------
# The generator: xoshiro256++ per path, ziggurat normals

_ZIG_LAYERS, _ZIG_R, _ZIG_V = 128, 3.442619855899, 9.91256303526217e-3


def _ziggurat_tables() -> tuple[np.ndarray, np.ndarray]:
    """Doornik's layer edges X (129) and ratios X[i + 1] / X[i] (128) for R and V above."""
    edges = np.zeros(_ZIG_LAYERS + 1)
    f = math.exp(-0.5 * _ZIG_R * _ZIG_R)
    edges[0], edges[1] = _ZIG_V / f, _ZIG_R
    for i in range(2, _ZIG_LAYERS):
        edges[i] = math.sqrt(-2.0 * math.log(_ZIG_V / edges[i - 1] + f))
        f = math.exp(-0.5 * edges[i] * edges[i])
    return edges, edges[1:] / edges[:-1]


_ZIG_X, _ZIG_RATIO = _ziggurat_tables()
_TO_UNIT = 2.0**-53


@numba.njit(error_model="numpy")
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@numba.njit(error_model="numpy")
def _next(s0, s1, s2, s3):
    """One xoshiro256++ draw: (64 random bits, the new state)."""
    result = _rotl(s0 + s3, 23) + s0
    t = s1 << np.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    return result, s0, s1, s2, s3


@numba.njit(error_model="numpy")
def _open_unit(bits):
    """A uniform number in (0, 1) from the top 53 of 64 random bits."""
    return (np.float64(bits >> np.uint64(11)) + 0.5) * _TO_UNIT


@numba.njit(error_model="numpy")
def _fast_normal(bits):
    """The ziggurat's first try from 64 bits: (candidate, u, layer, accepted)."""
    layer = np.int64(bits & np.uint64(_ZIG_LAYERS - 1))
    u = 2.0 * (np.float64(np.int64(bits >> np.uint64(11))) * _TO_UNIT) - 1.0
    return u * _ZIG_X[layer], u, layer, abs(u) < _ZIG_RATIO[layer]


@numba.njit(error_model="numpy")
def _slow_normal(u, layer, s0, s1, s2, s3):
    """The ziggurat after a rejected first try (u, layer): a normal and the new state."""
    while True:
        if layer == 0:  # the tail beyond R (Marsaglia 1964)
            while True:
                bits, s0, s1, s2, s3 = _next(s0, s1, s2, s3)
                x = math.log(_open_unit(bits)) / _ZIG_R
                bits, s0, s1, s2, s3 = _next(s0, s1, s2, s3)
                y = math.log(_open_unit(bits))
                if -2.0 * y >= x * x:
                    return (x - _ZIG_R if u < 0.0 else _ZIG_R - x), s0, s1, s2, s3
        x = u * _ZIG_X[layer]
        f0 = math.exp(-0.5 * (_ZIG_X[layer] ** 2 - x * x))
        f1 = math.exp(-0.5 * (_ZIG_X[layer + 1] ** 2 - x * x))
        bits, s0, s1, s2, s3 = _next(s0, s1, s2, s3)
        if f1 + _open_unit(bits) * (f0 - f1) < 1.0:
            return x, s0, s1, s2, s3
        bits, s0, s1, s2, s3 = _next(s0, s1, s2, s3)
        candidate, u, layer, accepted = _fast_normal(bits)
        if accepted:
            return candidate, s0, s1, s2, s3


_ONE_BITS = np.uint64(0x3FF0000000000000)


@numba.njit(error_model="numpy")
def _draw_tile(states, j0, m, count, z):
    """Standard normals into ``z`` (count, m) of paths j0 .. j0 + m - 1, advancing their states.

    Step by step, all paths of the tile at once: the generator and the first try of the
    ziggurat (98.8 % accepted) in loops over the paths that the compiler vectorises, then
    the rejected ones one by one. The uniform of the first try is the top 52 bits as the
    mantissa of a number in [1, 2).
    """
    s = np.ascontiguousarray(states[j0 : j0 + m].T)  # (4, m): one array, rows of lanes
    raw = np.empty(m, dtype=np.uint64)
    mantissas = np.empty(m, dtype=np.uint64)
    ones_to_twos = mantissas.view(np.float64)
    us = np.empty(m)
    for k in range(count):
        for jj in range(m):
            a0, a1, a2, a3 = s[0, jj], s[1, jj], s[2, jj], s[3, jj]
            total = a0 + a3
            raw[jj] = ((total << np.uint64(23)) | (total >> np.uint64(41))) + a0
            t = a1 << np.uint64(17)
            a2 ^= a0
            a3 ^= a1
            a1 ^= a2
            a0 ^= a3
            a2 ^= t
            s[0, jj], s[1, jj], s[2, jj] = a0, a1, a2
            s[3, jj] = (a3 << np.uint64(45)) | (a3 >> np.uint64(19))
        for jj in range(m):
            mantissas[jj] = (raw[jj] >> np.uint64(12)) | _ONE_BITS
        for jj in range(m):
            us[jj] = 2.0 * ones_to_twos[jj] - 3.0
        row = z[k]
        for jj in range(m):
            row[jj] = us[jj] * _ZIG_X[raw[jj] & np.uint64(_ZIG_LAYERS - 1)]
        for jj in range(m):
            layer = np.int64(raw[jj] & np.uint64(_ZIG_LAYERS - 1))
            if abs(us[jj]) >= _ZIG_RATIO[layer]:
                row[jj], s[0, jj], s[1, jj], s[2, jj], s[3, jj] = _slow_normal(
                    us[jj], layer, s[0, jj], s[1, jj], s[2, jj], s[3, jj]
                )
    states[j0 : j0 + m] = s.T


@numba.njit(cache=True, error_model="numpy")
def standard_normals(states, count):
    """The next ``count`` standard normals of every path, shape (count, paths).

    ``states`` (paths, 4) uint64 is advanced in place.
    """
    paths = states.shape[0]
    out = np.empty((count, paths))
    for j0 in range(0, paths, TILE_PATHS):
        m = min(paths, j0 + TILE_PATHS) - j0
        z = np.empty((count, m))
        _draw_tile(states, j0, m, count, z)
        out[:, j0 : j0 + m] = z
    return out


#: numpy's SeedSequence constants (its hash of the entropy pool and its output).
_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43B0D7E5, 0x931E8875, 0x8B51F9DD, 0x58F38DED
_MIX_MULT_L, _MIX_MULT_R, _XSHIFT, _POOL = 0xCA01F9DD, 0x4973F715, 16, 4
_WORD = 0xFFFFFFFF


def seed_states(seed: int, first_path: int, paths: int) -> np.ndarray:
    """xoshiro256++ states (paths, 4) of paths ``first_path`` on: SeedSequence(seed)'s children.

    Path i's state is ``SeedSequence(seed, spawn_key=(i,)).generate_state(4, uint64)``,
    computed for all paths at once (SeedSequence's hash, vectorised over the spawn keys:
    one child at a time costs 20 us, 0.18 s for 8192 paths). Path indices at or above
    2^32, and a negative seed (which it refuses), take numpy's SeedSequence itself.
    """
    if seed < 0 or first_path + paths > 2**32:
        return np.vstack(
            [_seed_state(seed, index) for index in range(first_path, first_path + paths)]
        ).reshape(paths, 4)
    entropy = [np.full(paths, word, np.uint32) for word in _seed_words(seed)]
    entropy += [np.zeros(paths, np.uint32)] * max(0, _POOL - len(entropy))  # padded: a key follows
    entropy.append(np.arange(first_path, first_path + paths, dtype=np.uint32))
    pool = _mixed_pool(entropy)
    words, constant = [], _INIT_B
    for index in range(8):  # 4 uint64 = 8 uint32, taken cyclically from the pool
        value = pool[index % _POOL] ^ np.uint32(constant)
        constant = constant * _MULT_B & _WORD
        value = value * np.uint32(constant)
        words.append(value ^ (value >> _XSHIFT))
    low, high = (np.stack(words[part::2], axis=1).astype(np.uint64) for part in (0, 1))
    states = low | (high << np.uint64(32))
    states[~states.any(axis=1), 0] = 1  # the one state xoshiro cannot leave
    return states


def _seed_state(seed: int, index: int) -> np.ndarray:
    state = np.random.SeedSequence(seed, spawn_key=(index,)).generate_state(4, np.uint64)
    if not state.any():
        state[0] = 1
    return state


def _seed_words(seed: int) -> list[int]:
    """A non-negative int as SeedSequence takes it: 32-bit words, least significant first."""
    words = [seed & _WORD]
    seed >>= 32
    while seed:
        words.append(seed & _WORD)
        seed >>= 32
    return words


def _mixed_pool(entropy: list[np.ndarray]) -> list[np.ndarray]:
    """SeedSequence's pool of four words from its entropy words, each an array over paths."""
    constant = _INIT_A

    def hashed(value):
        nonlocal constant
        value = value ^ np.uint32(constant)
        constant = constant * _MULT_A & _WORD
        value = value * np.uint32(constant)
        return value ^ (value >> _XSHIFT)

    def mixed(x, y):
        value = x * np.uint32(_MIX_MULT_L) - y * np.uint32(_MIX_MULT_R)
        return value ^ (value >> _XSHIFT)

    pool = [hashed(entropy[i]) for i in range(_POOL)]
    for source in range(_POOL):
        for target in range(_POOL):
            if source != target:
                pool[target] = mixed(pool[target], hashed(pool[source]))
    for source in range(_POOL, len(entropy)):
        for target in range(_POOL):
            pool[target] = mixed(pool[target], hashed(entropy[source]))
    return pool


# ---------------------------------------------------------------------------------------
# Sine and cosine the compiler vectorises (fdlibm's kernels, Cody-Waite reduction)

_PIO2_1, _PIO2_2, _PIO2_3 = 1.57079632673412561417e00, 6.07710050630396597660e-11, (
    2.02226624879595063154e-21
)
_TWO_OVER_PI = 6.36619772367581382433e-01
#: Largest |angle| (rad) the three-part reduction keeps to a few ulp.
LARGEST_ANGLE = 2.0**19 * math.pi / 2.0


@numba.njit(error_model="numpy")
def _sincos(angle):
    k = np.floor(angle * _TWO_OVER_PI + 0.5)
    r = ((angle - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    s = r + r * z * (
        -1.66666666666666324348e-01
        + z
        * (
            8.33333333332248946124e-03
            + z
            * (
                -1.98412698298579493134e-04
                + z
                * (
                    2.75573137070700676789e-06
                    + z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)
                )
            )
        )
    )
    c = (
        1.0
        - 0.5 * z
        + z
        * z
        * (
            4.16666666666666019037e-02
            + z
            * (
                -1.38888888888741095749e-03
                + z
                * (
                    2.48015872894767294178e-05
                    + z
                    * (
                        -2.75573143513906633035e-07
                        + z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)
                    )
                )
            )
        )
    )
    quadrant = k - 4.0 * np.floor(0.25 * k)  # 0, 1, 2 or 3
    odd = (quadrant == 1.0) | (quadrant == 3.0)
    sine = c if odd else s
    cosine = s if odd else c
    sine = -sine if quadrant >= 2.0 else sine
    cosine = -cosine if (quadrant == 1.0) | (quadrant == 2.0) else cosine
    return sine, cosine


@numba.njit(cache=True, error_model="numpy")
def sincos(angles):
    """sin and cos of ``angles`` (rad, |angle| <= LARGEST_ANGLE) as the kernel computes them."""
    sines, cosines = np.empty_like(angles), np.empty_like(angles)
    for i in range(angles.size):
        sines[i], cosines[i] = _sincos(angles[i])
    return sines, cosines


# ---------------------------------------------------------------------------------------
# The steps


@numba.njit(error_model="numpy")
def _block(c, row):
    return (
        c[row, 0], c[row, 1], c[row, 2], c[row, 3],
        c[row + 1, 0], c[row + 1, 1], c[row + 1, 2], c[row + 1, 3],
        c[row + 2, 0], c[row + 2, 1], c[row + 2, 2], c[row + 2, 3],
        c[row + 3, 0], c[row + 3, 1], c[row + 3, 2], c[row + 3, 3],
    )  # fmt: skip


@numba.njit(error_model="numpy")
def _apply(m, y0, y1, y2, y3):
    return (
        m[0] * y0 + m[1] * y1 + m[2] * y2 + m[3] * y3,
        m[4] * y0 + m[5] * y1 + m[6] * y2 + m[7] * y3,
        m[8] * y0 + m[9] * y1 + m[10] * y2 + m[11] * y3,
        m[12] * y0 + m[13] * y1 + m[14] * y2 + m[15] * y3,
    )


@numba.njit(error_model="numpy")
def _finite_energy(y0, y1, y2, y3, w0):
    return np.isfinite(math.sqrt(w0 * w0 * (y0 * y0 + y2 * y2) + (y1 * y1 + y3 * y3)))


@numba.njit(error_model="numpy")
def _rotation_coefficients(dw, theta, a, b):
    """a = sin(theta dW) / theta and b = (1 - cos(theta dW)) / theta^2, from sin and cos of half."""
    for jj in range(dw.size):
        sine, cosine = _sincos(0.5 * theta * dw[jj])
        a[jj] = 2.0 * sine * cosine / theta
        b[jj] = 2.0 * sine * sine / (theta * theta)


@numba.njit(error_model="numpy")
def _tile(
    stencils, k_offset, scheme, theta, x, z, j0, m, dt, first_step, stride, records,
    record_from, watch, first_bad, w0, velocity_noise,
):  # fmt: skip
    sets, count = x.shape[0], z.shape[0]
    sq = math.sqrt(dt)
    varying = stencils.shape[0] > 1
    dw = np.empty(m)
    coef_a = np.empty(m)
    coef_b = np.empty(m)
    for p in range(sets):
        x0 = x[p, 0, j0 : j0 + m]
        x1 = x[p, 1, j0 : j0 + m]
        x2 = x[p, 2, j0 : j0 + m]
        x3 = x[p, 3, j0 : j0 + m]
        th = theta[p]
        for k in range(count):
            c = stencils[k_offset + k if varying else 0, p]
            m0 = _block(c, 0)
            m1 = _block(c, 4)
            for jj in range(m):
                dw[jj] = z[k, jj] * sq
            if scheme == EXPONENTIAL:
                m2 = _block(c, 8)
                if th > 0.0:
                    _rotation_coefficients(dw, th, coef_a, coef_b)
                else:
                    for jj in range(m):
                        coef_a[jj] = dw[jj]
                        coef_b[jj] = 0.5 * dw[jj] * dw[jj]
                for jj in range(m):
                    y0, y1, y2, y3 = x0[jj], x1[jj], x2[jj], x3[jj]
                    p0, p1, p2, p3 = _apply(m0, y0, y1, y2, y3)
                    q0, q1, q2, q3 = _apply(m1, y0, y1, y2, y3)
                    r0, r1, r2, r3 = _apply(m2, y0, y1, y2, y3)
                    a, b = coef_a[jj], coef_b[jj]
                    x0[jj] = p0 + (a * q0 + b * r0)
                    x1[jj] = p1 + (a * q1 + b * r1)
                    x2[jj] = p2 + (a * q2 + b * r2)
                    x3[jj] = p3 + (a * q3 + b * r3)
            elif scheme == MILSTEIN and velocity_noise:
                m2 = _block(c, 8)
                for jj in range(m):  # rows 0 and 2 of C1 and C2 are zero
                    y0, y1, y2, y3 = x0[jj], x1[jj], x2[jj], x3[jj]
                    p0, p1, p2, p3 = _apply(m0, y0, y1, y2, y3)
                    q1 = m1[4] * y0 + m1[5] * y1 + m1[6] * y2 + m1[7] * y3
                    q3 = m1[12] * y0 + m1[13] * y1 + m1[14] * y2 + m1[15] * y3
                    r1 = m2[4] * y0 + m2[5] * y1 + m2[6] * y2 + m2[7] * y3
                    r3 = m2[12] * y0 + m2[13] * y1 + m2[14] * y2 + m2[15] * y3
                    a = dw[jj]
                    x0[jj] = p0
                    x1[jj] = p1 + a * (q1 + a * r1)
                    x2[jj] = p2
                    x3[jj] = p3 + a * (q3 + a * r3)
            elif scheme == MILSTEIN:
                m2 = _block(c, 8)
                for jj in range(m):
                    y0, y1, y2, y3 = x0[jj], x1[jj], x2[jj], x3[jj]
                    p0, p1, p2, p3 = _apply(m0, y0, y1, y2, y3)
                    q0, q1, q2, q3 = _apply(m1, y0, y1, y2, y3)
                    r0, r1, r2, r3 = _apply(m2, y0, y1, y2, y3)
                    a = dw[jj]
                    x0[jj] = p0 + a * (q0 + a * r0)
                    x1[jj] = p1 + a * (q1 + a * r1)
                    x2[jj] = p2 + a * (q2 + a * r2)
                    x3[jj] = p3 + a * (q3 + a * r3)
            elif velocity_noise:
                for jj in range(m):  # rows 0 and 2 of C1 are zero
                    y0, y1, y2, y3 = x0[jj], x1[jj], x2[jj], x3[jj]
                    p0, p1, p2, p3 = _apply(m0, y0, y1, y2, y3)
                    q1 = m1[4] * y0 + m1[5] * y1 + m1[6] * y2 + m1[7] * y3
                    q3 = m1[12] * y0 + m1[13] * y1 + m1[14] * y2 + m1[15] * y3
                    a = dw[jj]
                    x0[jj] = p0
                    x1[jj] = p1 + a * q1
                    x2[jj] = p2
                    x3[jj] = p3 + a * q3
            else:
                for jj in range(m):
                    y0, y1, y2, y3 = x0[jj], x1[jj], x2[jj], x3[jj]
                    p0, p1, p2, p3 = _apply(m0, y0, y1, y2, y3)
                    q0, q1, q2, q3 = _apply(m1, y0, y1, y2, y3)
                    a = dw[jj]
                    x0[jj] = p0 + a * q0
                    x1[jj] = p1 + a * q1
                    x2[jj] = p2 + a * q2
                    x3[jj] = p3 + a * q3
            step = first_step + k_offset + k + 1
            if watch:
                for jj in range(m):
                    if first_bad[p, j0 + jj] < 0 and not _finite_energy(
                        x0[jj], x1[jj], x2[jj], x3[jj], w0
                    ):
                        first_bad[p, j0 + jj] = step
            if step % stride == 0 and step // stride >= record_from:
                r = step // stride - record_from
                for jj in range(m):
                    records[r, p, 0, j0 + jj] = x0[jj]
                    records[r, p, 1, j0 + jj] = x1[jj]
                    records[r, p, 2, j0 + jj] = x2[jj]
                    records[r, p, 3, j0 + jj] = x3[jj]


def advance(
    stencils, scheme, theta, x, normals, states, dt, first_step, stride, records, record_from,
    watch, first_bad, w0, velocity_noise=False,
):  # fmt: skip
    """Take ``normals.shape[0]`` steps (see :func:`_advance`): tiles on numba's threads.

    One tile runs serially: a parallel launch costs milliseconds when the other cores
    are busy, more than a few paths' steps.
    """
    tiles = (x.shape[2] + TILE_PATHS - 1) // TILE_PATHS
    kernel = _advance_parallel if tiles > 1 and numba.get_num_threads() > 1 else _advance_serial
    kernel(
        stencils, scheme, theta, x, normals, states, dt, first_step, stride, records,
        record_from, watch, first_bad, w0, velocity_noise,
    )  # fmt: skip


def _advance(
    stencils, scheme, theta, x, normals, states, dt, first_step, stride, records, record_from,
    watch, first_bad, w0, velocity_noise,
):  # fmt: skip
    """Take ``normals.shape[0]`` steps of every set and path, in place.

    Args:
        stencils: (count or 1, P, 8 or 12, 4) step matrices [C0; C1; (C2)].
        scheme: EULER, MILSTEIN or EXPONENTIAL.
        theta: (P,) noise rotation rate of each set, rad/sqrt(s) (exponential scheme).
        x: (P, 4, N) states, advanced in place.
        normals: (count, N) standard normals to use, or (count, 0) to draw them from
            ``states`` ((N, 4) uint64 generator states, advanced in place).
        dt: step, s. first_step: index of the first step taken here.
        stride, records, record_from: after global step n with n % stride == 0, the
            state goes to records[n // stride - record_from] ((R, P, 4, N)).
        watch, first_bad, w0: when ``watch``, the first step whose energy norm (scale w0)
            is not finite goes to first_bad (P, N) where it is still < 0.
        velocity_noise: rows 0 and 2 of C1 and C2 are zero (the noise acts on the
            velocities only, as in the ring SDE): Euler and Milstein skip them.
    """
    paths = x.shape[2]
    count = normals.shape[0]
    drawing = normals.shape[1] == 0
    tiles = (paths + TILE_PATHS - 1) // TILE_PATHS
    # One buffer for every tile's normals, taken before the threads start: allocating a
    # block's normals (128 KiB) inside the loop made glibc map and unmap memory, and the
    # page faults of two threads queued on the process's memory map (1.4x, not 2x).
    buffers = np.empty((tiles, min(count, BLOCK_STEPS), TILE_PATHS))
    for tile in numba.prange(tiles):
        j0 = tile * TILE_PATHS
        m = min(paths, j0 + TILE_PATHS) - j0
        for k0 in range(0, count, BLOCK_STEPS):
            steps = min(count, k0 + BLOCK_STEPS) - k0
            z = buffers[tile, :steps, :m]
            if drawing:
                _draw_tile(states, j0, m, steps, z)
            else:
                z[:, :] = normals[k0 : k0 + steps, j0 : j0 + m]
            _tile(
                stencils, k0, scheme, theta, x, z, j0, m, dt, first_step, stride, records,
                record_from, watch, first_bad, w0, velocity_noise,
            )  # fmt: skip


def _named(function, name):
    """A copy of ``function`` called ``name``.

    numba's cache files a function under its module, name and first line, not its flags:
    the serial and parallel compilations of one function would share one entry, and the
    parallel one, loaded from the serial one's, ran on one thread.
    """
    copy = types.FunctionType(
        function.__code__, function.__globals__, name, function.__defaults__,
        function.__closure__,
    )  # fmt: skip
    copy.__qualname__ = name
    return copy


_advance_parallel = numba.njit(parallel=True, cache=True, error_model="numpy")(
    _named(_advance, "_advance_parallel")
)
_advance_serial = numba.njit(cache=True, error_model="numpy")(_named(_advance, "_advance_serial"))
