"""The ``sim_rig`` fixture's rig: built from the test's configuration, closed safe after it.

After the test, whatever it did (faults injected, STOP latched, a run left half-way),
:func:`close_rig` ends every injected fault, puts the rig in its safe state (a serial
driver reconnects to a restored link on its next command), releases every port and
task, and then checks the simulated world itself: the table's last planned motion at
rest, the generator at its floor without a sweep, the shaker off. A rig it could not
make safe fails the test's teardown, naming what is not.
"""

import sys
from typing import Any

import pytest

from drivers.interfaces import SafeStateError
from labgyro.errors import InputError
from labgyro.operator import Prompt
from labgyro.rig import Rig, build_rig
from labgyro.testing.config import (
    as_config,
    marker_overrides,
    realtime_config,
    simulated_config,
)

#: Safe states tried after the test: the first may spend itself reopening a restored link.
SAFE_STATE_TRIES = 2


def open_rig(given: Any, node: Any, hardware_file: str | None, capture: Any) -> Rig:
    """The rig of ``given`` (``sim_rig_config``) with ``node``'s markers applied."""
    config = as_config(given)
    overrides = marker_overrides(node)
    if hardware_file is not None:
        if overrides or node.get_closest_marker("realtime") is not None:
            pytest.fail(
                f"a hardware test runs on {hardware_file}: its sim_rig and realtime markers "
                "apply to the simulated rig only; remove them",
                pytrace=False,
            )
        return build_rig(config, operator=PromptingOperator(capture))
    refused = ""
    try:
        if node.get_closest_marker("realtime") is not None:
            config = realtime_config(config)
        config = simulated_config(config, **overrides)
    except (InputError, TypeError) as error:
        refused = str(error)
    if refused:  # out of the except block: the line alone, no chained traceback
        pytest.fail(f"sim_rig: {refused}", pytrace=False)
    if not config.simulated:
        pytest.fail(
            f"sim_rig_config gave {config.source}, a {config.backend} rig: sim_rig builds the "
            "simulated rig (mark the test 'hardware' to run it on the real one)",
            pytrace=False,
        )
    return build_rig(config)


def close_rig(rig: Rig) -> None:
    """Faults cleared, the safe state reached, everything released, the world checked."""
    for link in rig.links.values():
        link.faults.clear()
    failure: SafeStateError | None = None
    try:
        for _ in range(SAFE_STATE_TRIES):
            try:
                rig.safe_state()
            except SafeStateError as error:
                failure = error
            else:
                failure = None
                break
    finally:
        rig.release()
    if failure is not None:
        pytest.fail(f"sim_rig was not left safe after the test: {failure}", pytrace=False)
    unsafe = unsafe_in_world(rig)
    if unsafe:
        pytest.fail(
            "sim_rig was not left safe after the test: the simulated " + "; ".join(unsafe),
            pytrace=False,
        )


def unsafe_in_world(rig: Rig) -> list[str]:
    """What the simulated world shows unsafe ([] on hardware, or when all is safe).

    Instruments the operator switched off by hand (``rig.powered_off``) are not judged.
    """
    world = rig.world
    if world is None:
        return []
    found = []
    final = world.table._plan[-1]
    if "table" not in rig.powered_off and (final.rate != 0.0 or final.acceleration != 0.0):
        found.append(f"table is still moving (its last motion: {final.rate:g} rad/s)")
    generator = world.generator
    if "generator" not in rig.powered_off and (
        generator.sweep is not None or generator.amplitude > generator.limits.min_amplitude
    ):
        found.append(
            f"generator outputs {generator.amplitude:g} Vpp (floor "
            f"{generator.limits.min_amplitude:g} Vpp), sweep {generator.sweep is not None}"
        )
    if "shaker" not in rig.powered_off and world.shaker.state().mode.value != "off":
        found.append(f"shaker is {world.shaker.state().mode.value}")
    return found


class PromptingOperator:
    """The operator of a hardware test: each prompt is asked on the terminal (Enter when
    done, ``n`` to decline), pytest's capture of output and input suspended meanwhile."""

    def __init__(self, capture: Any) -> None:
        self._capture = capture

    def ask(self, prompt: Prompt) -> bool:
        from labgyro.commands.run import TerminalOperator

        if self._capture is None:
            return TerminalOperator().ask(prompt)
        self._capture.suspend(in_=True)
        try:
            print(file=sys.stderr)
            return TerminalOperator().ask(prompt)
        finally:
            self._capture.resume()
