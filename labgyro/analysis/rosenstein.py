"""Largest Lyapunov exponent of a series by Rosenstein's method (Appendix B.3.3, corrected).

Rosenstein, Collins and De Luca (1993): embed the series (:mod:`labgyro.analysis.embedding`),
pair every point Y[i] with its nearest neighbour Y[j(i)] among the points more than one
mean period away in time (:mod:`labgyro.analysis.mean_period`), follow each pair for k
steps and average the log of the separation,

    d(k) = < ln |Y[i + k] - Y[j(i) + k]| >_i,

which grows as d(0) + lambda k dt while the separation is small. The slope of d against
k, per sample, times the sampling rate fs is the largest exponent lambda in 1/s. (The
thesis's driver B.3.4 multiplies by fs = N/h = N^2/T instead of 1/dt, which inflates its
exponents by the number of samples N.)

Differences from the thesis's code, each for a reason:

* Neighbours come from a k-d tree, not an M x M distance loop (see
  :func:`nearest_neighbours`): exact, and seconds instead of hours at 1.5e5 samples.
* The reference points are the first M - K of the M points, so every pair stays inside
  the record for all K steps and d(k) averages the same pairs at every k. The thesis lets
  pairs drop out as k grows; on a decaying (or growing) record the pairs that drop out are
  the latest, with the smallest (largest) separations, which biases the slope by up to
  half of the rate being measured.
* The fit range is chosen by a stated rule (:func:`linear_region`), not 10 .. end - 50 of
  a curve followed over the whole record, most of which is saturated.

A linear oscillation is measured as well as a chaotic one: the separation of two
solutions of a linear system is itself a solution, so on a record decaying as
exp(-zeta w0 t) every pair's separation decays at that rate, and d(k) falls with slope
-zeta w0 for as long as the signal stands above the noise. Once the record sinks into
measurement noise the pairs there no longer separate and the slope is biased towards 0:
analyse the part of a decay that is well above the noise floor.
"""

import math
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy.spatial import cKDTree

from labgyro.analysis.embedding import DEFAULT_DIMENSION, embed, embedding_span
from labgyro.analysis.mean_period import MeanPeriod, mean_period_samples
from labgyro.analysis.mutual_information import mutual_information_delay
from labgyro.analysis.series import (
    checked_count,
    checked_sampling_rate,
    checked_series,
    standardised,
)
from labgyro.errors import InputError

#: Steps followed by default, in mean periods.
DEFAULT_STEPS_IN_PERIODS = 5

#: Least rise left from the start of the automatic fit to saturation, ln of a ratio.
MINIMUM_ROOM = 1.0

#: Most neighbour indices held at once during the search (memory bound, entries).
_QUERY_BUDGET = 2_000_000

#: Series samples held at once while following the pairs (entries; sized for the cache).
_DIVERGENCE_BUDGET = 250_000

#: Neighbours asked of the tree in the first round; the count grows fourfold per round.
_FIRST_QUERY = 8


def nearest_neighbours(points: np.ndarray, exclusion: int) -> np.ndarray:
    """Index of the nearest neighbour of every point among those more than ``exclusion`` away.

    ``points`` is an M x m array of delay vectors; the result j[i] minimises the Euclidean
    distance |Y[i] - Y[j]| over |i - j| > ``exclusion`` (samples). A k-d tree is asked for
    the k nearest points, and the points whose k are all too close in time are asked again
    with k four times larger, so the search is exact at O(M log M) cost for ordinary data,
    without an M x M matrix. Raises InputError unless M >= 2 (exclusion + 1), which gives
    every point a candidate.
    """
    count = len(points)
    if count < 2 * (exclusion + 1):
        raise InputError(
            f"{count} points are too few for neighbours more than {exclusion} samples apart: "
            f"at least {2 * (exclusion + 1)} needed"
        )
    tree = cKDTree(points)
    neighbours = np.full(count, -1, dtype=np.intp)
    pending = np.arange(count)
    wanted = _FIRST_QUERY
    while pending.size:
        wanted = min(wanted, count)
        for chunk in np.array_split(pending, math.ceil(pending.size * wanted / _QUERY_BUDGET)):
            _, found = tree.query(points[chunk], k=wanted)
            found = found.reshape(chunk.size, wanted)
            eligible = np.abs(found - chunk[:, None]) > exclusion
            resolved = eligible.any(axis=1)
            first = eligible.argmax(axis=1)
            neighbours[chunk[resolved]] = found[resolved, first[resolved]]
        pending = pending[neighbours[pending] < 0]
        wanted *= 4
    return neighbours


def mean_log_divergence(
    values: np.ndarray, dimension: int, delay: int, neighbours: np.ndarray, steps: int
) -> np.ndarray:
    """d(k) = <ln |Y[i + k] - Y[j(i) + k]|> over the reference points i, k = 0 .. steps.

    Y are the delay vectors of the series ``values``; ``neighbours`` holds j(i) for the
    first len(neighbours) points, all of which must stay inside the embedding for
    ``steps`` steps. Pairs at zero separation are left out of the mean (as in the thesis);
    d(k) is NaN where every pair is. Unit: ln of the unit of ``values``.

    The squared separation is summed from the series itself, sum_c e(k + c tau)^2 with
    e(t) = x[i + t] - x[j(i) + t], for blocks of pairs at a time: a few times faster than
    gathering the m-vectors at each step, in bounded memory.
    """
    span = embedding_span(dimension, delay)
    windows = sliding_window_view(values, steps + span + 1)
    total = np.zeros(steps + 1)
    count = np.zeros(steps + 1)
    block = max(1, _DIVERGENCE_BUDGET // windows.shape[1])
    for begin in range(0, neighbours.size, block):
        first = np.arange(begin, min(begin + block, neighbours.size))
        difference = windows[first] - windows[neighbours[first]]
        difference *= difference
        squared = difference[:, : steps + 1].copy()
        for column in range(1, dimension):
            squared += difference[:, column * delay : column * delay + steps + 1]
        separated = squared > 0.0
        total += np.log(squared, where=separated, out=np.zeros_like(squared)).sum(axis=0)
        count += separated.sum(axis=0)
    with np.errstate(invalid="ignore"):
        return 0.5 * total / count


def saturation_level(points: np.ndarray) -> float:
    """<ln |Y[i] - Y[i + M/2]|>: the mean log separation of points half the record apart.

    Pairs at zero separation are left out; NaN if every pair is. Unit: ln of the points'
    unit.
    """
    half = len(points) // 2
    separation = points[:half] - points[half : 2 * half]
    squared = np.einsum("ij,ij->i", separation, separation)
    separated = squared[squared > 0.0]
    return 0.5 * float(np.mean(np.log(separated))) if separated.size else math.nan


@dataclass(frozen=True)
class LyapunovEstimate:
    """The largest Lyapunov exponent of a series and how it was found.

    Attributes:
        exponent: lambda, 1/s (slope of ``divergence`` against ``time`` over ``fit_range``).
        divergence: d(k), k = 0 .. steps: mean ln of the separation, in the series' unit
            (NaN at a step where every pair has zero separation).
        time: k / fs for each d(k), s.
        fit_range: (first, last) step of the least-squares fit, both included.
        delay: embedding delay, samples.
        dimension: embedding dimension.
        mean_period: the mean period, also the smallest time separation of a pair.
        saturation: mean ln separation of points half the record apart, in the series'
            unit: the level at which d(k) levels off.
    """

    exponent: float
    divergence: np.ndarray
    time: np.ndarray
    fit_range: tuple[int, int]
    delay: int
    dimension: int
    mean_period: MeanPeriod
    saturation: float


def largest_lyapunov_exponent(
    series,
    sampling_rate: float,
    *,
    dimension: int = DEFAULT_DIMENSION,
    delay: int | None = None,
    steps: int | None = None,
    fit_range: tuple[int, int] | None = None,
) -> LyapunovEstimate:
    """Rosenstein's estimate of the largest Lyapunov exponent of ``series``, 1/s.

    ``series`` is sampled at ``sampling_rate`` Hz. ``delay`` (samples) defaults to the first
    minimum of the average mutual information, ``steps`` to five mean periods, and
    ``fit_range`` (first and last step, both included) to :func:`linear_region`. Raises
    InputError for a series that is non-finite, constant or too short (naming the samples
    needed), a bad dimension, delay, steps or fit range, or a sampling rate <= 0.
    """
    rate = checked_sampling_rate(sampling_rate)
    values = checked_series(series, minimum_length=5)
    dimension = checked_count(dimension, "embedding dimension", minimum=1)
    delay = mutual_information_delay(values) if delay is None else delay
    delay = checked_count(delay, "embedding delay", minimum=1)
    period = mean_period_samples(values)
    exclusion = math.floor(period)
    if steps is None:
        steps = math.ceil(DEFAULT_STEPS_IN_PERIODS * period)
    steps = checked_count(steps, "number of steps", minimum=1)
    needed = embedding_span(dimension, delay) + steps + 2 * (exclusion + 1)
    if values.size < needed:
        raise InputError(
            f"series of {values.size} samples is too short: dimension {dimension} with delay "
            f"{delay}, {steps} steps and neighbours more than {exclusion} samples apart need "
            f"at least {needed} samples"
        )
    z, log_scale = standardised(values)
    points = embed(z, dimension, delay)
    neighbours = nearest_neighbours(points[: len(points) - steps], exclusion)
    divergence = mean_log_divergence(z, dimension, delay, neighbours, steps) + log_scale
    saturation = saturation_level(points) + log_scale
    if fit_range is None:
        fit_range = linear_region(divergence, saturation, math.ceil(period))
    else:
        fit_range = _checked_fit_range(fit_range, divergence)
    first, last = fit_range
    fitted = np.arange(first, last + 1)
    slope_per_sample = np.polyfit(fitted, divergence[fitted], 1)[0]
    return LyapunovEstimate(
        exponent=float(slope_per_sample * rate),
        divergence=divergence,
        time=np.arange(steps + 1) / rate,
        fit_range=fit_range,
        delay=delay,
        dimension=dimension,
        mean_period=MeanPeriod(samples=period, seconds=period / rate),
        saturation=saturation,
    )


def linear_region(divergence: np.ndarray, saturation: float, start: int) -> tuple[int, int]:
    """The automatic fit range (first, last step) of a divergence curve.

    The fit starts at step ``start``, one mean period: before it the curve still carries
    the selection of each pair as nearest (its initial separation is unusually small, and
    in a flow it takes about an orbit to turn into the most unstable direction), which
    steepens the first steps. It ends at the last step before d(k) first rises past
    half-way from d(start) to ``saturation`` (the separation has grown to the geometric
    mean of its value at the start and at saturation), where the curve starts to bend
    over; a curve that does not rise so far (a decay) is fitted to its last step.

    Raises InputError when d(start) is not at least ``MINIMUM_ROOM`` (a factor e) below
    saturation, as for noise, or fewer than two steps remain, saying which.
    """
    steps = divergence.size - 1
    if start >= steps:
        raise InputError(
            f"{steps} steps do not reach past the first mean period ({start} steps) "
            "that the automatic fit range skips; give more steps or a fit range"
        )
    if not np.isfinite(divergence[start]):
        raise InputError(
            f"every pair has zero separation at step {start}, one mean period: the series "
            "repeats itself exactly and has no divergence to fit"
        )
    room = saturation - divergence[start]
    if not room >= MINIMUM_ROOM:
        raise InputError(
            f"at step {start}, one mean period, the divergence is {room:.3g} below its "
            f"saturation level, less than the {MINIMUM_ROOM:g} that the automatic fit "
            "range needs (a series too short or noise-like); give a fit range"
        )
    below = divergence[start:] <= divergence[start] + room / 2.0
    last = start + (below.size if below.all() else int(np.argmin(below))) - 1
    if last <= start:
        raise InputError(
            f"the divergence rises half-way to saturation within one step of step {start}; "
            "there is no linear region to fit automatically; give a fit range"
        )
    return start, last


def _checked_fit_range(fit_range, divergence: np.ndarray) -> tuple[int, int]:
    """``fit_range`` as (first, last) with 0 <= first < last <= steps over finite d(k)."""
    steps = divergence.size - 1
    try:
        first, last = fit_range
    except (TypeError, ValueError):
        raise InputError(f"fit range {fit_range!r} must be a pair (first, last) of steps") from None
    first = checked_count(first, "first step of the fit range", minimum=0, maximum=steps - 1)
    last = checked_count(last, "last step of the fit range", minimum=first + 1, maximum=steps)
    undefined = np.flatnonzero(~np.isfinite(divergence[first : last + 1]))
    if undefined.size:
        raise InputError(
            f"fit range ({first}, {last}) includes step {first + undefined[0]}, where every "
            "pair has zero separation"
        )
    return first, last
