"""The mean period of a series: the reciprocal of the mean frequency of its power spectrum.

Rosenstein, Collins and De Luca (1993) use it as the smallest time separation of two
nearest neighbours. The mean frequency is the power-weighted average

    f_mean = sum_k f_k P(f_k) / sum_k P(f_k)      over the bins f_k > 0 of the one-sided spectrum,

with P the periodogram of the demeaned series under a periodic Hann window (the window
keeps the leakage of a tone that does not fit the record a whole number of times from
biasing the mean frequency). Broadband noise raises f_mean and so shortens the period.
This replaces the thesis's peak-counting ``meanperiod`` of B.3.2, which needs a smooth
signal and fails on noisy rig data.
"""

from dataclasses import dataclass

import numpy as np

from labgyro.analysis.series import checked_sampling_rate, checked_series, standardised


@dataclass(frozen=True)
class MeanPeriod:
    """The mean period of a series.

    Attributes:
        samples: the period in samples (>= 2, not rounded).
        seconds: the same in s.
    """

    samples: float
    seconds: float


def mean_period(series, sampling_rate: float) -> MeanPeriod:
    """The mean period of ``series`` sampled at ``sampling_rate`` Hz (see the module text).

    Raises InputError for a series shorter than 4 samples, non-finite or constant, or a
    sampling rate that is not finite and > 0.
    """
    rate = checked_sampling_rate(sampling_rate)
    samples = mean_period_samples(checked_series(series, minimum_length=4))
    return MeanPeriod(samples=samples, seconds=samples / rate)


def mean_period_samples(values: np.ndarray) -> float:
    """The mean period, in samples, of a series that has passed ``checked_series``."""
    z, _ = standardised(values)
    window = np.hanning(z.size + 1)[:-1]
    power = np.abs(np.fft.rfft(z * window)[1:]) ** 2
    frequency = np.fft.rfftfreq(z.size)[1:]  # cycles per sample
    # A varying series has power above zero frequency: the window is zero only at sample 0.
    return float(power.sum() / (frequency * power).sum())
