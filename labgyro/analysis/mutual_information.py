"""Average mutual information of a series and its lagged copy, and the delay it suggests.

For lag L the pairs (x[i], x[i + L]), i = 0 .. n - L - 1, are binned on a B x B grid of
equal bins spanning [min x, max x] (the histogram estimate of Appendix B.3.1), and

    I(L) = sum_ab p_ab log2(p_ab / (p_a p_b))      bits,

with p_a, p_b the marginals of the same pairs. The delay of an embedding is the first
local minimum of I(L) (Fraser and Swinney 1986). B defaults to the thesis's Sturges count
floor(1 + log2 n + 0.5), fixed for every lag (the thesis recomputes it from n - L, which
makes I(L) jump where n - L crosses a power of two).

On a smooth deterministic signal the pairs lie on a curve, and a single grid makes I(L)
jagged as the curve slides across the cells: a clean sine shows spurious minima at a few
lags. So I(L) is averaged over ``grids`` histograms offset from each other by 1/grids of
a bin (an average shifted histogram; grids = 1 is the plain histogram of the thesis), and
the delay is the first lag lower than every other within P/16 lags (P the mean period).
Even so, the minimum of a clean sine is flat (I rises by about 0.02 bits within 10 % of
T/4) and is found within about 15 % of T/4 at 250 or more samples a period, within about
35 % at 30-130; noise in measured data smooths I(L).

Searched lags: the thesis's ``mai`` defaults to 20 lags, but a slowly sampled oscillation
has its first minimum near a quarter of its period, about 125 samples at the thesis's
sampling, so the default search reaches one mean period (at least 20 lags, at most n/2 - 1).
"""

import math
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from labgyro.analysis.mean_period import mean_period_samples
from labgyro.analysis.series import checked_count, checked_series, standardised
from labgyro.errors import InputError

#: Fewest lags the delay search covers by default (the thesis's ``mai`` default).
MINIMUM_SEARCH_LAGS = 20

#: Histogram grids averaged by default (offset by a quarter bin from each other).
DEFAULT_GRIDS = 4

#: Lags evaluated at a time while looking for the first minimum.
_SEARCH_BLOCK = 64


@dataclass(frozen=True)
class MutualInformation:
    """I(L) for the lags 0 .. max_lag.

    Attributes:
        lags: the lags L, samples.
        bits: I(L), bits.
        bins: bins per axis of each histogram grid.
    """

    lags: np.ndarray
    bits: np.ndarray
    bins: int


def average_mutual_information(
    series, max_lag: int, *, bins: int | None = None, grids: int = DEFAULT_GRIDS
) -> MutualInformation:
    """I(L) of ``series`` for L = 0 .. ``max_lag`` samples (see the module text).

    Raises InputError for a non-finite or constant series, ``max_lag`` outside
    [0, n/2 - 1], ``bins`` < 2 or ``grids`` < 1.
    """
    values = checked_series(series, minimum_length=4)
    max_lag = checked_count(max_lag, "maximum lag", minimum=0, maximum=_lag_limit(values.size))
    indices, bins = _bin_indices(values, bins, grids)
    lags = np.arange(max_lag + 1)
    return MutualInformation(lags=lags, bits=_information(indices, bins, lags), bins=bins)


def mutual_information_delay(
    series, *, max_lag: int | None = None, bins: int | None = None, grids: int = DEFAULT_GRIDS
) -> int:
    """The first minimum of I(L), samples: the embedding delay.

    The minimum is the first lag whose I is lower than at every other lag within P/16 (P
    the mean period in samples, at least 1 lag; see :func:`first_local_minimum`).
    ``max_lag`` defaults to one mean period (at least 20 lags, at most n/2 - 1); lags are
    evaluated in blocks until the minimum is found. Raises InputError, naming the lags
    searched, when there is none below ``max_lag``, and for a series shorter than 5
    samples, non-finite or constant.
    """
    values = checked_series(series, minimum_length=5)
    limit = _lag_limit(values.size)
    period = mean_period_samples(values)
    if max_lag is None:
        max_lag = min(max(MINIMUM_SEARCH_LAGS, math.ceil(period)), limit)
    max_lag = checked_count(max_lag, "maximum lag", minimum=2, maximum=limit)
    reach = max(1, round(period / 16))
    indices, bins = _bin_indices(values, bins, grids)
    bits = np.empty(0)
    while bits.size <= max_lag:
        lags = np.arange(bits.size, min(bits.size + _SEARCH_BLOCK, max_lag + 1))
        bits = np.concatenate([bits, _information(indices, bins, lags)])
        minimum = first_local_minimum(bits, reach)
        if minimum is not None:
            return minimum
    raise InputError(
        f"average mutual information has no local minimum within lags 0 .. {max_lag} "
        f"samples; give a larger maximum lag (at most {limit}) or the delay itself"
    )


def first_local_minimum(values: np.ndarray, reach: int = 1) -> int | None:
    """Index of the first value lower than every other within ``reach`` places, or None.

    A run of equal values counts as one place and is returned by its first index. The
    last ``reach`` places are never minima, since what follows them is not known.
    """
    starts = np.flatnonzero(np.concatenate([[True], values[1:] != values[:-1]]))
    runs = values[starts]
    if runs.size <= reach + 1:
        return None
    padded = np.concatenate([np.full(reach, np.inf), runs])
    windows = sliding_window_view(padded, 2 * reach + 1)
    others = np.minimum(windows[:, :reach].min(axis=1), windows[:, reach + 1 :].min(axis=1))
    minima = np.flatnonzero(runs[1 : runs.size - reach] < others[1:]) + 1
    return int(starts[minima[0]]) if minima.size else None


def _lag_limit(length: int) -> int:
    """Largest lag allowed for a series of ``length`` samples (the thesis's n/2 - 1)."""
    return (length - 1) // 2


def _bin_count(length: int, bins: int | None) -> int:
    """``bins``, checked, or by default the thesis's Sturges count for ``length`` samples."""
    if bins is None:
        return math.floor(1 + math.log2(length) + 0.5)
    return checked_count(bins, "number of bins", minimum=2)


def _bin_indices(values: np.ndarray, bins: int | None, grids: int) -> tuple[list[np.ndarray], int]:
    """The cell index of every sample on each of ``grids`` grids of ``bins`` equal bins.

    Grid g is offset by g / grids of a bin, so it needs bins + 1 cells; grid 0 is the plain
    histogram over [min, max] (the maximum in the last bin) and leaves its last cell empty.
    """
    bins = _bin_count(values.size, bins)
    grids = checked_count(grids, "number of histogram grids", minimum=1)
    z, _ = standardised(values)
    scaled = (z - z.min()) / (z.max() - z.min()) * bins
    plain = np.minimum(np.floor(scaled), bins - 1).astype(np.intp)
    shifted = [np.floor(scaled + grid / grids).astype(np.intp) for grid in range(1, grids)]
    return [plain, *shifted], bins


def _information(grids: list[np.ndarray], bins: int, lags: np.ndarray) -> np.ndarray:
    """I(L), bits, for each lag in ``lags``, averaged over the grids' cell indices."""
    cells = bins + 1
    n = grids[0].size
    bits = np.zeros(lags.size)
    for indices in grids:
        for position, lag in enumerate(lags):
            pairs = indices[: n - lag] * cells + indices[lag:]
            joint = np.bincount(pairs, minlength=cells * cells).reshape(cells, cells) / (n - lag)
            first, second = joint.sum(axis=1), joint.sum(axis=0)
            occupied = joint > 0
            ratio = joint[occupied] / np.outer(first, second)[occupied]
            bits[position] += float(np.sum(joint[occupied] * np.log2(ratio)))
    return bits / len(grids)
