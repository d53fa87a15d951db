"""Delay embedding (phase-space reconstruction) of a scalar series.

Row i of the embedding is the point

    Y[i] = (x[i], x[i + tau], ..., x[i + (m - 1) tau]),      i = 0 .. M - 1,

with m the dimension, tau the delay in samples and M = n - (m - 1) tau points, as the
thesis's ``psr_deneme`` (Appendix B.3.3) builds it. The values keep the series' unit.
"""

import numpy as np

from labgyro.analysis.mutual_information import mutual_information_delay
from labgyro.analysis.series import checked_count, checked_series
from labgyro.errors import InputError

#: The embedding dimension of the thesis (Appendix B.3.4).
DEFAULT_DIMENSION = 5


def delay_embedding(series, dimension: int = DEFAULT_DIMENSION, delay: int | None = None):
    """The M x m array of delay vectors of ``series`` (see the module text).

    ``delay`` (samples) defaults to the first minimum of the average mutual information
    (:func:`labgyro.analysis.mutual_information.mutual_information_delay`). Raises
    InputError for a dimension or delay < 1, and for a series too short to give one point,
    naming the number of samples needed.
    """
    values = checked_series(series)
    dimension = checked_count(dimension, "embedding dimension", minimum=1)
    delay = mutual_information_delay(values) if delay is None else delay
    delay = checked_count(delay, "embedding delay", minimum=1)
    needed = embedding_span(dimension, delay) + 1
    if values.size < needed:
        raise InputError(
            f"series of {values.size} samples is too short to embed: dimension {dimension} "
            f"with delay {delay} needs at least {needed} samples"
        )
    return embed(values, dimension, delay)


def embedding_span(dimension: int, delay: int) -> int:
    """(m - 1) tau: the samples spanned by one delay vector beyond its first, samples."""
    return (dimension - 1) * delay


def embed(values: np.ndarray, dimension: int, delay: int) -> np.ndarray:
    """The delay vectors of checked ``values`` for checked ``dimension`` and ``delay``."""
    count = values.size - embedding_span(dimension, delay)
    columns = [values[c * delay : c * delay + count] for c in range(dimension)]
    return np.stack(columns, axis=1)
