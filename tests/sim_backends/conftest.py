"""Helpers of the simulated-rig tests: steady-state amplitudes by a least-squares sine fit."""

import math

import numpy as np
import pytest

from labgyro.stochastic import forced
from sim_backends.config import ProbeSettings, RigSettings, RingSettings
from sim_backends.world import World


def _quiet_settings(**ring) -> RigSettings:
    """The default rig with noiseless, spotless probes and the given ring settings."""
    probes = (
        ProbeSettings("antinode", 0.0, noise=0.0, spot_half_angle=0.0),
        ProbeSettings("node", math.pi / 4, noise=0.0, spot_half_angle=0.0),
    )
    return RigSettings(ring=RingSettings(**ring), probes=probes)


def _steady_amplitudes(world: World, frequency: float, settle: float, measure: float) -> np.ndarray:
    """Complex amplitude X (V, signal Re(X exp(j w t))) of each probe after ``settle`` s."""
    world.advance(settle)
    samples = world.advance(measure)
    times = (samples.start_index + np.arange(len(samples.volts))) / samples.rate
    phase = 2.0 * math.pi * frequency * times
    basis = np.column_stack([np.cos(phase), np.sin(phase), np.ones_like(phase)])
    probes = samples.volts[:, : len(world.settings.probes)]
    (cosine, sine, _), *_ = np.linalg.lstsq(basis, probes, rcond=None)
    return cosine - 1j * sine


@pytest.fixture
def quiet_settings():
    """Factory of noiseless rig settings."""
    return _quiet_settings


@pytest.fixture
def steady_amplitudes():
    """The sine fit at the drive frequency."""
    return _steady_amplitudes


@pytest.fixture
def world() -> World:
    """The default simulated rig."""
    return World()


#: Every compiled kernel the world and its ring use.
WORLD_KERNELS = {"propagate_varying", "held_input_midpoints", "propagate_sampled"}


@pytest.fixture(params=["numpy steps", "compiled steps"])
def world_steps(request, monkeypatch):
    """Run a test on the world's numpy steps (as without numba), then on its compiled ones."""
    if request.param == "compiled steps":
        pytest.importorskip("numba")
        monkeypatch.setattr(forced, "COMPILE_AFTER_STEPS", -1)
        monkeypatch.setattr(forced, "_warm", set(WORLD_KERNELS))
    else:
        monkeypatch.setattr(forced, "compiled_after_warm_up", lambda *arguments: None)
    return request.param
