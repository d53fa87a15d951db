"""Signal analysis of rig and simulated data: plain functions on arrays with explicit rates (SI)."""

from labgyro.analysis.embedding import DEFAULT_DIMENSION, delay_embedding
from labgyro.analysis.mean_period import MeanPeriod, mean_period
from labgyro.analysis.mutual_information import (
    MutualInformation,
    average_mutual_information,
    mutual_information_delay,
)
from labgyro.analysis.rosenstein import (
    LyapunovEstimate,
    largest_lyapunov_exponent,
    linear_region,
    mean_log_divergence,
    nearest_neighbours,
)
from labgyro.analysis.spectra import band_pass, cross_spectrum

__all__ = [
    "DEFAULT_DIMENSION",
    "LyapunovEstimate",
    "MeanPeriod",
    "MutualInformation",
    "average_mutual_information",
    "band_pass",
    "cross_spectrum",
    "delay_embedding",
    "largest_lyapunov_exponent",
    "linear_region",
    "mean_log_divergence",
    "mean_period",
    "mutual_information_delay",
    "nearest_neighbours",
]
