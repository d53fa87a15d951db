"""The ring SDE (thesis Chapter 3): model, integrators, ensembles and exact moments.

Pure numerics in SI units; see manuals/theory.md, "The stochastic model".
"""

from labgyro.stochastic.model import Interpretation, RingSDE
from labgyro.stochastic.moments import mean, moment_operator, second_moment
from labgyro.stochastic.noise import BrownianMotion
from labgyro.stochastic.profiles import ConstantRate, RateFunction, RateProfile, ThesisRamp
from labgyro.stochastic.schemes import Scheme
from labgyro.stochastic.simulate import (
    THESIS_INITIAL_STATE,
    Keep,
    SimulationResult,
    energy_norm,
    simulate,
)

__all__ = [
    "THESIS_INITIAL_STATE",
    "BrownianMotion",
    "ConstantRate",
    "Interpretation",
    "Keep",
    "RateFunction",
    "RateProfile",
    "RingSDE",
    "Scheme",
    "SimulationResult",
    "ThesisRamp",
    "energy_norm",
    "mean",
    "moment_operator",
    "second_moment",
    "simulate",
]
