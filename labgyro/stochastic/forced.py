"""The forced ring under a sampled table rate: the exact-drift integrator of the simulated rig.

The modal equations M q'' + (G(Omega) + D) q' + K(Omega, Omega') q = F(t) in first-order
form, X = [q1, q1', q2, q2'] (m, m/s),

    X' = A(t) X + B F(t),   B = [0, M^-1 row 1, 0, M^-1 row 2]  (rows of the 4 x 2 matrix),

with A(t) the drift of :class:`~labgyro.stochastic.model.RingSDE` (no noise, Ito: the
deterministic drift) at the sampled rate Omega(t) (rad/s) and its derivative (rad/s^2).
The rate here is a regular function (the table's rate plus the shaker's band-limited
fluctuation), not white noise, so no stochastic calculus enters.

Per step of length h, A is held at its value at the step's midpoint, as in the
exponential scheme, and F (m/s^2, modal force per unit modal mass) is linear between
its samples at the step's ends (first-order hold). For that A and F the step is exact:

    X_{n+1} = Phi X_n + Gamma0 F_n + Gamma1 (F_{n+1} - F_n) / h,

with Phi = expm(A h) and Gamma0, Gamma1 the integrals of expm(A s) B against the
force's value and slope, which are the upper-right blocks of expm(Z h),
Z = [[A, B, 0], [0, 0, I], [0, 0, 0]] (:func:`step_flow` sums them together). The
recurrence is solved for a whole run of steps at once by a doubling (prefix) scan; a
constant rate reuses cached matrices. Where the rate changes every step (the shaker on)
and numba is installed, :mod:`labgyro.stochastic.forced_kernels` computes the same step
matrices one step at a time in compiled code and applies them in order, once the process
has taken COMPILE_AFTER_STEPS such steps (short ramps stay in numpy: numba's start-up
would cost more than they do); the simulated world's block of steps and probe samples
has its own kernel there, on the same step. The errors are
those of the holds: O((w h)^2) from the force (about (w h)^2 / 12 in amplitude for a
sine of w rad/s) and O(h^2) from the midpoint rate; there is no noise term (the rig's
randomness enters through the rate samples and the probes).
"""

import dataclasses
import functools
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from labgyro.errors import InputError
from labgyro.ring import RingConstants
from labgyro.stochastic.model import Interpretation, RingSDE
from labgyro.stochastic.profiles import ConstantRate, RateFunction
from labgyro.validation import require_non_negative, require_positive

#: Largest balanced norm of a matrix handed to the Taylor series after scaling.
_TAYLOR_NORM = 0.25
#: Truncation error allowed relative to the norm's first neglected term: half a unit roundoff.
_TAYLOR_TOLERANCE = 2.0**-54
#: Constant-rate step matrices kept.
_CACHE_SIZE = 64


def step_flow(
    drift: np.ndarray, input_matrix: np.ndarray, step: float, scale: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Phi = expm(A h), Gamma0 = int_0^h expm(A s) ds B, Gamma1 = int_0^h expm(A (h - s)) s ds B.

    ``drift`` is A (shape (..., n, n), 1/s), ``input_matrix`` B (n x m), ``step`` h (s) and
    ``scale`` (n,) a diagonal similarity S that balances A (for the ring w0 on the
    displacements, 1 on the velocities). The Taylor series of the three are summed
    together from the powers of S A S^-1 h / 2^s, scaled to a norm x below 0.25, to the
    first order whose term x^m / m! is below half a unit roundoff, and then doubled s
    times: Phi(2h) = Phi^2, Gamma0(2h) = (Phi + I) Gamma0, Gamma1(2h) = (Phi + I) Gamma1
    + h Gamma0. These are the blocks of expm([[A, B, 0], [0, 0, I], [0, 0, 0]] h).
    """
    balanced = scale[:, None] * drift / scale[None, :] * step
    norm = float(np.max(np.sum(np.abs(balanced), axis=-2), initial=0.0))
    doublings = max(0, math.ceil(math.log2(norm / _TAYLOR_NORM))) if norm > 0.0 else 0
    balanced = balanced / 2.0**doublings
    norm /= 2.0**doublings
    power = np.broadcast_to(np.eye(drift.shape[-1]), drift.shape)
    flow, first, second = power.copy(), power.copy(), 0.5 * power
    order, factorial = 0, 1.0
    while factorial * _TAYLOR_TOLERANCE < norm ** (order + 1) or order < 1:
        order += 1
        factorial *= order
        power = power @ balanced
        flow = flow + power / factorial
        first = first + power / (factorial * (order + 1))
        second = second + power / (factorial * (order + 1) * (order + 2))
    h = step / 2.0**doublings
    unscale = 1.0 / scale[:, None] * scale[None, :]
    flow = flow * unscale
    gamma0 = (first * unscale) @ input_matrix * h
    gamma1 = (second * unscale) @ input_matrix * h * h
    identity = np.eye(drift.shape[-1])
    for _ in range(doublings):
        gamma1 = (flow + identity) @ gamma1 + h * gamma0
        gamma0 = (flow + identity) @ gamma0
        flow = flow @ flow
        h *= 2.0
    return flow, gamma0, gamma1


def linear_recurrence(matrices: np.ndarray, inputs: np.ndarray, initial: np.ndarray) -> np.ndarray:
    """x_1 .. x_T of x_{k+1} = P_k x_k + u_k, by a doubling scan (log2 T vectorised passes).

    ``matrices`` is one (n x n) matrix for every step or a (T, n, n) array, ``inputs`` is
    (T, n) and ``initial`` x_0 is (n,). Returns (T, n).
    """
    states = np.array(inputs, dtype=float)
    if states.shape[0] == 0:
        return states
    constant = matrices.ndim == 2
    power = matrices if constant else np.array(matrices, dtype=float)
    states[0] += (power if constant else power[0]) @ initial
    shift = 1
    while shift < states.shape[0]:
        if constant:
            states[shift:] += states[:-shift] @ power.T
            power = power @ power
        else:
            states[shift:] += (power[shift:] @ states[:-shift, :, None])[..., 0]
            power[shift:] = power[shift:] @ power[:-shift]
        shift *= 2
    return states


#: Steps taken in numpy (changing-rate ring steps and the simulated world's steps) before
#: the compiled ones pay for numba's start-up (about a second); 20000 steps of 0.5 ms take
#: about 0.2 s in numpy.
COMPILE_AFTER_STEPS = 20_000
_steps_seen = 0


@functools.cache
def _compiled_steps():
    """:mod:`labgyro.stochastic.forced_kernels`, or None without numba (looked up once)."""
    try:
        import labgyro.stochastic.forced_kernels as forced_kernels
    except ImportError:
        return None
    return forced_kernels


#: The kernels compiled (or loaded from numba's cache) by a warm-up, by name.
_warm: set[str] = set()
_warming: set[str] = set()
_warm_lock = threading.Lock()


def kernel_array(values: np.ndarray) -> np.ndarray:
    """``values`` as the compiled kernels take them: C-contiguous float64.

    numba compiles a kernel once per layout of its arrays, and a layout the warm-up did not
    see is compiled on the caller's thread, holding numba's compiler lock for seconds on a
    machine without the cache (a DAQ read waiting on it times out).
    """
    return np.ascontiguousarray(values, dtype=float)


def kernels_ready(*names: str) -> bool:
    """Whether numba is installed and each named kernel has been compiled for use."""
    return _compiled_steps() is not None and all(name in _warm for name in names)


def compiled_after_warm_up(steps: int, name: str, sample: Callable[[Any], Any]):
    """The compiled kernels once this process has taken COMPILE_AFTER_STEPS steps (counted
    by the callers, ``steps`` now) and kernel ``name`` is compiled; None meanwhile (numpy
    takes the step).

    Compiling takes seconds, and the world steps under the served rig's lock, where a
    driver's reply or a DAQ block would wait for it: so the first call past the threshold
    compiles in a background thread, by running ``sample(kernels)`` (the kernel on a few
    steps of the same arrays, so of the same types), and numpy goes on until it is done.
    """
    global _steps_seen
    _steps_seen += steps
    if _steps_seen <= COMPILE_AFTER_STEPS or (kernels := _compiled_steps()) is None:
        return None
    if name in _warm:
        return kernels
    with _warm_lock:
        if name in _warming:
            return None
        _warming.add(name)

    def warm_up() -> None:
        sample(kernels)
        _warm.add(name)

    threading.Thread(target=warm_up, name=f"numba warm-up {name}", daemon=True).start()
    return None


def held_input_midpoints(
    step_matrix: np.ndarray,
    step_input: np.ndarray,
    half_matrix: np.ndarray,
    half_input: np.ndarray,
    drive: np.ndarray,
    state: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """States at the step midpoints (T, n) and after the last step (n,) of a held input.

    x_{k+1} = P x_k + p u_k and x_{k+1/2} = Q x_k + q u_k for the exact whole-step (P, p)
    and half-step (Q, q) maps of x' = F x + g u with u = ``drive`` (T,) held over each step.
    """
    drive = np.ascontiguousarray(drive, dtype=float)
    kernel = compiled_after_warm_up(
        drive.size,
        "held_input_midpoints",
        lambda k: k.held_input_midpoints(
            step_matrix, step_input, half_matrix, half_input, drive[:2], np.array(state, float)
        ),
    )
    if kernel is not None:
        end = np.array(state, dtype=float)
        middle = kernel.held_input_midpoints(
            step_matrix, step_input, half_matrix, half_input, drive, end
        )
        return middle, end
    ends = linear_recurrence(step_matrix, np.outer(drive, step_input), state)
    starts = np.vstack([state, ends[:-1]])
    return starts @ half_matrix.T + np.outer(drive, half_input), ends[-1]


@dataclass(frozen=True)
class ForcedRing:
    """The ring's modal equations with a sampled rate and force, integrated with step ``step``.

    Attributes:
        constants: ring constants (gamma, kappa1 in 1/s^2, kappa2).
        damping_ratio: zeta, >= 0; D = 2 zeta diag(w01, w02).
        step: integration step h, s (> 0).
        mass_matrix: 2 x 2 mass matrix (identity: uniform ring).
        damping_frequencies: (w01, w02), rad/s; by default the natural frequencies at rest
            with this mass matrix (physical damping does not follow the table rate).
        rate_derivative_terms: keep the Omega' gamma J stiffness term (the Euler force).
    """

    constants: RingConstants
    damping_ratio: float
    step: float
    mass_matrix: np.ndarray = field(default_factory=lambda: np.eye(2))
    damping_frequencies: tuple[float, float] | None = None
    rate_derivative_terms: bool = False
    _sde: RingSDE = field(init=False, repr=False, compare=False)
    _cache: dict = field(init=False, repr=False, compare=False, default_factory=dict)

    def __post_init__(self) -> None:
        require_non_negative("damping ratio", self.damping_ratio)
        require_positive("integration step", self.step, "s")
        sde = RingSDE(
            self.constants,
            Interpretation.ITO,
            damping_ratio=self.damping_ratio,
            intensity=0.0,
            profile=ConstantRate(0.0),
            mass_matrix=self.mass_matrix,
            rate_derivative_terms=self.rate_derivative_terms,
            damping_frequencies=self.damping_frequencies,
        )
        object.__setattr__(self, "_sde", sde)
        object.__setattr__(self, "mass_matrix", sde.mass_matrix)
        object.__setattr__(self, "damping_frequencies", sde.damping_frequencies)

    @property
    def input_matrix(self) -> np.ndarray:
        """B, 4 x 2: the modal force (m/s^2) enters the accelerations through M^-1."""
        if "input" not in self._cache:
            matrix = np.zeros((4, 2))
            matrix[1::2] = np.linalg.inv(self.mass_matrix)
            self._cache["input"] = matrix
        return self._cache["input"].copy()

    def drift(self, rates: np.ndarray, rate_derivatives: np.ndarray | None = None) -> np.ndarray:
        """A at each rate (rad/s) and rate derivative (rad/s^2), shape (T, 4, 4), 1/s.

        Built by :meth:`RingSDE.drift` through a profile that returns the samples.
        """
        rates, derivatives = self._checked_rates(rates, rate_derivatives)
        profile = RateFunction(
            rate=lambda index: rates[index.astype(int)],
            derivative=lambda index: derivatives[index.astype(int)],
            reference_rate=0.0,
        )
        sde = dataclasses.replace(self._sde, profile=profile)
        return sde.drift(np.arange(rates.size, dtype=float))[:, 0]

    def step_matrices(
        self, rates: np.ndarray, rate_derivatives: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Phi, Gamma0, Gamma1) of each step, shapes (T, 4, 4), (T, 4, 2), (T, 4, 2)."""
        drift = self.drift(rates, rate_derivatives)
        return step_flow(drift, self.input_matrix, self.step, self._scale())

    def _scale(self) -> np.ndarray:
        if "scale" not in self._cache:
            w0 = math.sqrt(self.constants.kappa1)
            self._cache["scale"] = np.array([w0, 1.0, w0, 1.0])
        return self._cache["scale"]

    def _compiled_varying(
        self, state: np.ndarray, rates: np.ndarray, derivatives: np.ndarray, forces: np.ndarray
    ):
        """The compiled kernels for these changing-rate steps, or None (see the warm-up)."""
        parts, inputs, scale = self.kernel_arrays()
        return compiled_after_warm_up(
            rates.size,
            "propagate_varying",
            lambda k: k.propagate_varying(
                parts,
                inputs,
                scale,
                self.step,
                *map(kernel_array, (state, rates[:2], derivatives[:2], forces[:3])),
            ),
        )

    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What the compiled kernels take with ``step``: A0 .. A3 (:meth:`_drift_parts`, (4, 4,
        4)), B (4, 2) and the balancing scale (4,)."""
        return self._drift_parts(), self.input_matrix, self._scale()

    def _drift_parts(self) -> np.ndarray:
        """A0 .. A3 with A(r, r') = A0 + r A1 + r^2 A2 + r' A3 (A is a quadratic in r)."""
        if "parts" not in self._cache:
            at = lambda rate, derivative: self.drift(np.array([rate]), np.array([derivative]))[0]  # noqa: E731
            rest, up, down = at(0.0, 0.0), at(1.0, 0.0), at(-1.0, 0.0)
            parts = [rest, 0.5 * (up - down), 0.5 * (up + down) - rest, at(0.0, 1.0) - rest]
            self._cache["parts"] = np.ascontiguousarray(parts)
        return self._cache["parts"]

    def propagate(
        self,
        state: np.ndarray,
        rates: np.ndarray,
        forces: np.ndarray,
        rate_derivatives: np.ndarray | None = None,
    ) -> np.ndarray:
        """States X_1 .. X_T after T steps from ``state`` X_0 (m, m/s), shape (T, 4).

        Args:
            state: X_0 = [q1, q1', q2, q2'].
            rates: table rate at each step's midpoint, rad/s, shape (T,).
            forces: modal force [F1, F2] at the step boundaries t_0 .. t_T, m/s^2, (T + 1, 2).
            rate_derivatives: rate derivative at each midpoint, rad/s^2, (T,); zero if None.
        """
        rates, derivatives = self._checked_rates(rates, rate_derivatives)
        forces = np.asarray(forces, dtype=float)
        if forces.shape != (rates.size + 1, 2):
            raise InputError(
                f"forces of shape {forces.shape} do not give the {rates.size + 1} step "
                "boundaries of the rates, 2 coordinates each"
            )
        state = np.asarray(state, dtype=float)
        if state.shape != (4,) or not np.isfinite(state).all():
            raise InputError(f"initial state {state!r} must be 4 finite numbers")
        if rates.size and (rates == rates[0]).all() and (derivatives == derivatives[0]).all():
            phi, gamma0, gamma1 = self._constant_matrices(float(rates[0]), float(derivatives[0]))
        elif (kernel := self._compiled_varying(state, rates, derivatives, forces)) is not None:
            parts, inputs, scale = self.kernel_arrays()
            return kernel.propagate_varying(
                parts, inputs, scale, self.step,
                *map(kernel_array, (state, rates, derivatives, forces)),
            )  # fmt: skip
        else:
            phi, gamma0, gamma1 = self.step_matrices(rates, derivatives)
        start, slope = forces[:-1, :, None], np.diff(forces, axis=0)[:, :, None] / self.step
        inputs = (gamma0 @ start + gamma1 @ slope)[..., 0]
        return linear_recurrence(phi, inputs, state)

    def _constant_matrices(
        self, rate: float, derivative: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        key = (rate, derivative)
        if key not in self._cache:
            if len(self._cache) >= _CACHE_SIZE:
                self._cache.clear()
            matrices = self.step_matrices(np.array([rate]), np.array([derivative]))
            self._cache[key] = tuple(matrix[0] for matrix in matrices)
        return self._cache[key]

    @staticmethod
    def _checked_rates(
        rates: np.ndarray, rate_derivatives: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        rates = np.asarray(rates, dtype=float)
        derivatives = (
            np.zeros_like(rates)
            if rate_derivatives is None
            else np.asarray(rate_derivatives, dtype=float)
        )
        if rates.ndim != 1 or derivatives.shape != rates.shape:
            raise InputError(
                f"rates of shape {rates.shape} and rate derivatives of shape "
                f"{derivatives.shape} must be 1-D and of one length"
            )
        if not (np.isfinite(rates).all() and np.isfinite(derivatives).all()):
            raise InputError("rates and rate derivatives must be finite")
        return rates, derivatives
