"""A small ring with w0 = 1 rad/s: the thesis's effects at a scale that runs in seconds."""

import pytest

from labgyro.ring import RingConstants

#: gamma and kappa2 of the wine-glass mode, kappa1 = 1 1/s^2.
UNIT_RING = RingConstants(gamma=0.8, kappa1=1.0, kappa2=-0.16)


@pytest.fixture
def unit_ring():
    return UNIT_RING
