"""labgyro's pytest plugin: hardware-in-the-loop tests of a lab's own protocols and instruments.

Installed with labgyro and registered under the ``pytest11`` entry point, so a plain
``pytest`` in any project finds its fixtures (manuals/developer-guide.md, "Testing your
own protocols and instruments"):

- ``sim_rig``: the simulated rig (the real drivers on the byte simulators and the
  simulated nidaqmx library, one world), built from ``sim_rig_config`` with the test's
  ``@pytest.mark.sim_rig(**overrides)`` applied: ``[simulation]`` keys
  (``damping_ratio=0.01``, ``operator_response_time="75 s"``, ``speed=1``, ``link="tcp"``)
  and the simulated instruments' quirks by section (``generator={"min_amplitude": "0 V"}``),
  written as in a rig file. Closed after the test, whatever it did, and checked safe.
- ``sim_rig_config``: the rig configuration (default: labgyro's simulated rig file); a
  test module overrides the fixture to start from its own rig file.
- ``run``: ``run(protocol, **parameters)`` runs a protocol (a name or a Protocol) on
  ``sim_rig`` with parameters as ``labgyro run --param`` takes them; returns a
  :class:`~labgyro.testing.runs.StoredRun` (``status``, ``results``, the outcome, and its
  run file's segments, events and samples).
- ``faults``: link faults of any served instrument (drop, restore, delay, stall, garble,
  clear) and the DAQ's (overflow, saturation), at once or at a rig time.
- ``wire``: the exact bytes each serial instrument's simulator received and answered;
  ``wire.expect(instrument, pairs)`` checks them as PyMeasure's ``expected_protocol``
  does, and a recorded transcript replays as the expected pairs.
- ``truth``: ``truth(rate_rad_s)``, what ``labgyro sim info --json`` prints at that rate,
  from the rig's own world.

Markers: ``realtime`` (the world at speed 1, the rig file's real DAQmx buffer) and
``hardware`` (the test on the real rig file given with ``--labgyro-rig FILE``; skipped
without it). A protocol, parameter or override key that does not exist fails the test in
one line naming it and the known ones.

This module imports only pytest and the standard library: the fixtures import labgyro's
rig when a test asks for one, so the plugin costs nothing to a test that uses none. (Its
submodules are named apart from the fixtures: a submodule imported becomes an attribute of
this package, and would hide a fixture of its name.)
"""

from collections.abc import Iterator
from typing import Any

import pytest

#: The command-line option naming the real rig file of ``hardware`` tests.
RIG_OPTION = "--labgyro-rig"

_MARKERS = (
    "sim_rig(**overrides): the simulated rig's [simulation] keys and instrument quirks "
    "[simulation.<section>] for this test, written as in a rig file (labgyro.testing)",
    "realtime: the simulated rig at speed 1 with the rig file's DAQmx buffer (labgyro.testing)",
    f"hardware: the test on the real rig file given with {RIG_OPTION} FILE, skipped without "
    "it (labgyro.testing)",
)


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("labgyro", "labgyro's simulated and real rig")
    group.addoption(
        RIG_OPTION,
        metavar="FILE",
        default=None,
        help="the real rig file that tests marked 'hardware' run on (skipped without it)",
    )


def pytest_configure(config: pytest.Config) -> None:
    for line in _MARKERS:
        config.addinivalue_line("markers", line)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption(RIG_OPTION) is not None:
        return
    skip = pytest.mark.skip(reason=f"a hardware test: give the real rig file with {RIG_OPTION}")
    for item in items:
        if item.get_closest_marker("hardware") is not None:
            item.add_marker(skip)


@pytest.fixture
def sim_rig_config(request: pytest.FixtureRequest) -> Any:
    """The rig configuration ``sim_rig`` is built from, before the test's markers.

    labgyro's simulated rig file (``protocols/rigs/simulated.toml``), or for a test marked
    ``hardware`` the file given with ``--labgyro-rig``. Override this fixture in a test
    module (or conftest) to return a RigConfig or a rig file's path of your own.
    """
    from labgyro.testing.config import base_config

    return base_config(_hardware_file(request))


@pytest.fixture
def sim_rig(request: pytest.FixtureRequest, sim_rig_config: Any) -> Iterator[Any]:
    """The rig of ``sim_rig_config`` with the test's markers applied, closed and checked
    safe after the test (faults cleared first), STOP latched or not."""
    from labgyro.testing.rigs import close_rig, open_rig

    rig = open_rig(sim_rig_config, request.node, _hardware_file(request), _capture(request))
    yield rig
    close_rig(rig)


@pytest.fixture
def run(sim_rig: Any, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """``run(protocol, **parameters)``: the protocol run on ``sim_rig``; a StoredRun."""
    from labgyro.testing.runs import ProtocolRunner

    runner = ProtocolRunner(sim_rig, tmp_path_factory.mktemp("labgyro-runs"))
    yield runner
    runner.close()


@pytest.fixture
def faults(sim_rig: Any) -> Iterator[Any]:
    """Out-of-band faults of ``sim_rig``'s served instruments and DAQ, at once or at a rig time."""
    from labgyro.testing.injection import Faults

    injector = Faults(_simulated(sim_rig, "faults"))
    yield injector
    injector.close()


@pytest.fixture
def wire(sim_rig: Any) -> Iterator[Any]:
    """The bytes each serial instrument's simulator receives and answers, from now on."""
    from labgyro.testing.wire_log import Wire

    recorder = Wire(_simulated(sim_rig, "wire"))
    yield recorder
    recorder.close()


@pytest.fixture
def truth(sim_rig: Any) -> Any:
    """``truth(rate_rad_s=0.0)``: ``labgyro sim info --json``'s mapping at that table rate,
    from ``sim_rig``'s world as it is when called."""
    from labgyro.testing.runs import truth_of

    world = _simulated(sim_rig, "truth").world
    return lambda rate_rad_s=0.0: truth_of(world, rate_rad_s)


def unsafe(rig: Any) -> list[str]:
    """What ``rig``'s simulated world shows unsafe, one phrase each; [] when the table is at
    rest, the generator at its floor without a sweep and the shaker off (or on hardware)."""
    from labgyro.testing.rigs import unsafe_in_world

    return unsafe_in_world(rig)


def _hardware_file(request: pytest.FixtureRequest) -> str | None:
    """The real rig file of a test marked ``hardware`` (it is skipped without one)."""
    if request.node.get_closest_marker("hardware") is None:
        return None
    return request.config.getoption(RIG_OPTION)


def _capture(request: pytest.FixtureRequest) -> Any:
    """pytest's capture manager: a prompt on hardware suspends capturing to ask."""
    return request.config.pluginmanager.getplugin("capturemanager")


def _simulated(rig: Any, fixture: str) -> Any:
    """``rig``; the test fails in one line when it is not the simulated rig."""
    if rig.world is None:
        pytest.fail(
            f"the {fixture} fixture needs the simulated rig; this test runs on "
            f"{rig.config.source} ({rig.backend})",
            pytrace=False,
        )
    return rig
