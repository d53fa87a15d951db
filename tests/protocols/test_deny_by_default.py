"""STOP's latch is deny-by-default: every public method of every instrument, tried.

Every public method of every registered instrument kind on the simulated rig (the 1291BR,
the DS345 or the Keysight 33500, the DAQ-driven shaker, the NI DAQ) and of a plug-in's
(the demo thermometer and its heater) is called through the rig with arguments its
signature accepts, three times: unlatched, while STOP is latched, and after Release STOP.

The truth is the wire, not the declarations: the bytes each simulator received are
classed by the instrument's manual (queries, STO, SRV0, modulation off, the output's
floor, the relay open). A method whose unlatched call sent anything else must be refused
while latched, before a byte; one whose call sent only such bytes must pass. While
latched nothing but those bytes reaches a simulator, and the world gains no energy. After
Release STOP every method passes the latch again.
"""

import enum
import inspect
import math
import re
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from drivers.interfaces import (
    DAQ,
    Effect,
    FunctionGenerator,
    InterlockError,
    RateTable,
    Shaker,
    ShakerMode,
    effect_of,
)
from labgyro import instruments
from labgyro.rig import build_rig
from labgyro.rig_config import parse_rig_config
from labgyro.wrappers import unwrapped

FIXTURES = Path(__file__).parents[1] / "plugins" / "fixtures"
RIGS = Path(__file__).parents[2] / "protocols" / "rigs"

#: What each simulated instrument may receive while STOP is latched, by its manual:
#: queries, and commands that only take energy out.
ALLOWED_WHILE_LATCHED = {
    # 1291BR: stop, servo off, and the queries PPO, PVE, STA, MCO (INSTRUMENTS.md).
    "rate_table": re.compile(r"^(STO|SRV0|PPO|PVE|STA|MCO\s*[-+\d.]*)$"),
    # DS345: any query; modulation off; zero offset; the amplitude at its 10 mVpp floor.
    "generator-ds345": re.compile(r"^(.*\?|MENA\s*0|OFFS\s*0|AMPL\s*0?\.01VP)$"),
    # 33500: any query; sweep, burst, AM, FM, PM off; zero offset; the floor; relay open.
    "generator-keysight-33500": re.compile(
        r"^(.*\?|(SWE|BURS|AM|FM|PM):STAT OFF|VOLT:OFFS 0|VOLT 0\.002|OUTP OFF|OUTP:LOAD INF)$"
    ),
}
THERMOMETER_SECTION = '\n[thermometer]\nmodel = "demo-thermometer"\n'


@pytest.fixture(scope="module", autouse=True)
def plugin_kind():
    """The demo plug-in's thermometer registered as an entry point would register it."""
    sys.path.insert(0, str(FIXTURES))
    import labgyro_demo_plugin

    registry = instruments.kinds()
    registry[labgyro_demo_plugin.THERMOMETER.model] = labgyro_demo_plugin.THERMOMETER
    yield
    del registry[labgyro_demo_plugin.THERMOMETER.model]
    sys.path.remove(str(FIXTURES))


def _config(rig_file: Path):
    """The rig file with the plug-in's thermometer; replies may take 10 s (a loaded machine)."""
    config = parse_rig_config(rig_file.read_text() + THERMOMETER_SECTION, source=str(rig_file))
    slow = {"table": replace(config.table, timeout=10.0)}
    return replace(config, **slow, generator=replace(config.generator, timeout=10.0))


class Wire:
    """Every command each served simulator receives, as text, in order."""

    def __init__(self, rig) -> None:
        self.received: dict[str, list[str]] = {}
        for name, link in rig.links.items():
            simulator = getattr(link, "simulator", None)
            if simulator is None:
                continue
            self.received[name] = []
            simulator.respond = self._logged(name, simulator.respond)

    def _logged(self, name, respond):
        def logged(command: bytes) -> bytes:
            for part in command.decode("ascii", "replace").strip().split(";"):
                self.received[name].append(part.strip().upper())
            return respond(command)

        return logged

    def mark(self) -> dict[str, int]:
        return {name: len(commands) for name, commands in self.received.items()}

    def since(self, mark: dict[str, int]) -> dict[str, list[str]]:
        return {name: commands[mark[name] :] for name, commands in self.received.items()}


def _argument(parameter: inspect.Parameter):
    """A value of the parameter's annotated type, within every limit of the rig."""
    annotation = parameter.annotation
    if isinstance(annotation, type) and issubclass(annotation, enum.Enum):
        return next(iter(annotation))
    for kind, value in ((bool, False), (int, 1), (float, 1.0), (str, "x"), (tuple, ())):
        if annotation is kind or str(annotation) == kind.__name__:
            return value
    return 1.0 if "float" in str(annotation) else None


def _call(instrument, method: str):
    function = getattr(instrument, method)
    arguments = [
        _argument(p)
        for p in inspect.signature(function).parameters.values()
        if p.default is inspect.Parameter.empty
        and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
    ]
    try:
        function(*arguments)
    except InterlockError as error:
        if "STOP is latched" in str(error):
            return "refused"
        return "failed"
    except Exception:  # a wrong guess of an argument, a port "x": not the latch's business
        return "failed"
    return "passed"


def _public_methods(instrument) -> list[str]:
    driver = unwrapped(instrument)
    kind = type(driver)
    names = [
        name
        for name in dir(kind)
        if not name.startswith("_")
        and callable(getattr(kind, name, None))
        and not isinstance(getattr(kind, name), type)  # a nested class (Settings), not a call
    ]
    return sorted(names, key=lambda name: (name == "close", name))  # close last


def _wire_name(rig, section: str) -> str:
    name = instruments.roles()[section].name
    return f"generator-{rig.config.generator.model}" if section == "generator" else name


def _energy(rig) -> dict[str, object]:
    """What the world's instruments do: the table's planned rate and servo, the generator's
    amplitude over its floor, the shaker's mode, the plug-in's heater."""
    world = rig.world
    _, rate, _ = world.table.motion(np.array([world.time, world.time + 1e6]))
    return {
        "table moving": float(np.max(np.abs(rate))) > 0.0,
        "table servo": world.table.servo,
        "generator above floor": world.generator.amplitude > world.generator.limits.min_amplitude,
        "generator sweep": world.generator.sweep is not None,
        "shaker": world.shaker.state().mode is not ShakerMode.OFF,
        "heater": unwrapped(rig.others["thermometer"]).heater_w > 0.0,
    }


def _gained(before: dict[str, object], after: dict[str, object]) -> bool:
    """Whether anything in the world went from off to on."""
    return any(after[key] and not before[key] for key in before)


def _disallowed(rig, received: dict[str, list[str]]) -> list[str]:
    found = []
    for name, commands in received.items():
        pattern = ALLOWED_WHILE_LATCHED[
            f"generator-{rig.config.generator.model}" if name == "generator" else name
        ]
        found += [f"{name}: {c}" for c in commands if c and not pattern.match(c)]
    return found


@pytest.mark.parametrize("rig_file", ["simulated.toml", "keysight-33500.toml"])
def test_while_latched_only_reads_and_energy_removal_reach_an_instrument(rig_file):
    config = _config(RIGS / rig_file)
    rig = build_rig(config)
    wire = Wire(rig)
    tried, problems = 0, []
    try:
        _as_in_a_run(rig)
        for section, instrument in rig.instruments.items():
            for method in _public_methods(instrument):
                tried += 1
                if method != "close":
                    rig.stop("baseline")
                    rig.release_stop()
                    before = wire.mark()
                    energy = _energy(rig)
                    _call(instrument, method)
                    sent = wire.since(before)
                    energised = bool(_disallowed(rig, sent)) or _gained(energy, _energy(rig))
                else:
                    energised = False  # close only reaches the safe state
                rig.stop("the enumeration test")
                latched_at, energy = wire.mark(), _energy(rig)
                outcome = _call(instrument, method)
                received = wire.since(latched_at)
                if _disallowed(rig, received):
                    problems.append(f"{section}.{method} latched sent {_disallowed(rig, received)}")
                if _gained(energy, _energy(rig)):
                    problems.append(f"{section}.{method} latched: the world gained energy")
                if energised and outcome != "refused":
                    problems.append(f"{section}.{method} energises but was not refused")
                if not energised and outcome == "refused" and _sent_anything(sent):
                    problems.append(f"{section}.{method} only reads or removes but was refused")
                if method != "close":
                    rig.release_stop()
                    if _call(instrument, method) == "refused":
                        problems.append(f"{section}.{method} still refused after Release STOP")
    finally:
        rig.release()
    assert tried >= 60, f"only {tried} public methods found"
    assert not problems, "\n".join(problems)


def _as_in_a_run(rig) -> None:
    """Limits and a frequency set, as a run sets them: what a reconnect would send again."""
    rig.table.servo_on()
    rig.table.set_max_rate(math.radians(100.0))
    rig.table.set_acceleration(math.radians(50.0))
    rig.generator.set_frequency(10.4)


def _sent_anything(sent: dict[str, list[str]]) -> bool:
    return any(sent.values())


@pytest.mark.parametrize(
    "rig_file",
    ["simulated.toml", "keysight-33500.toml"],
)
def test_a_method_nobody_declared_is_refused_while_latched(rig_file):
    """Every undeclared public method is gated: the plug-in's heater, the generator's phase,
    the table's limits; every read and energy-removing one passes."""
    rig = build_rig(_config(RIGS / rig_file))
    try:
        rig.stop("test")
        for section, instrument in rig.instruments.items():
            for method in _public_methods(instrument):
                effect = effect_of(unwrapped(instrument), method)
                outcome = _call(instrument, method)
                if effect is None:
                    assert outcome == "refused", f"{section}.{method}: {outcome}"
                else:
                    assert outcome != "refused", f"{section}.{method} ({effect})"
    finally:
        rig.release()


@pytest.mark.parametrize(
    ("interface", "section"),
    [(RateTable, "table"), (FunctionGenerator, "generator"), (Shaker, "shaker"), (DAQ, "daq")],
)
@pytest.mark.parametrize("rig_file", ["simulated.toml", "keysight-33500.toml"])
def test_every_driver_declares_what_its_interface_declares(interface, section, rig_file):
    """The seam's reads and removals are what the rig needs while latched (the table's rate,
    a stop, a safe state): each driver must declare them the same."""
    rig = build_rig(_config(RIGS / rig_file))
    try:
        driver = unwrapped(rig.instrument(section))
        declared = {
            name: effect_of(interface, name)
            for name in dir(interface)
            if not name.startswith("_") and effect_of(interface, name) is not None
        }
        assert declared, "the interface declares nothing"
        assert {name: effect_of(driver, name) for name in declared} == declared
    finally:
        rig.release()


def test_the_latch_refuses_the_limits_frequency_phase_and_relay_and_sends_them_after_release():
    rig = build_rig(_config(RIGS / "keysight-33500.toml"))
    wire = Wire(rig)
    try:
        rig.stop("test")
        mark = wire.mark()
        refused = [
            lambda: rig.table.set_max_rate(math.radians(100.0)),
            lambda: rig.table.set_acceleration(math.radians(50.0)),
            lambda: rig.generator.set_frequency(10.4),
            lambda: rig.generator.output_on(),
        ]
        for call in refused:
            with pytest.raises(InterlockError, match="STOP is latched"):
                call()
        assert not any(wire.since(mark).values())  # before a byte
        rig.release_stop()
        for call in refused:
            call()
        sent = wire.since(mark)
        assert "MXV100" in sent["rate_table"] and "ACL50" in sent["rate_table"]
        assert "FREQ 10.4" in sent["generator"] and "OUTP ON" in sent["generator"]
        assert effect_of(unwrapped(rig.generator), "output_off") is Effect.REMOVES_ENERGY
    finally:
        rig.release()
