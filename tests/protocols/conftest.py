"""The simulated rig for protocol tests: labgyro's pytest plugin's (labgyro.testing).

The ``rig`` fixture is the plugin's ``sim_rig`` (real drivers over pseudo-terminals, one
world; closed, made safe and checked safe after each test); ``simulated_config`` is the
plugin's configuration with ``[simulation]`` keys overridden.
"""

import tomllib

import pytest

from labgyro.testing.config import simulated_config as overridden


def simulated_config(**simulation):
    """The example simulated rig, with ``simulation`` keys overridden (TOML values: text is
    read as TOML, so ``operator_response_time='"75 s"'``; numbers as they are)."""
    values = {
        key: tomllib.loads(f"value = {value}")["value"] if isinstance(value, str) else value
        for key, value in simulation.items()
    }
    return overridden(**values)


@pytest.fixture
def rig(sim_rig):
    """The default simulated rig: the plugin's ``sim_rig``."""
    return sim_rig
