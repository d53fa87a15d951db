"""The Rig: its instruments, the operator and the rig's clock, built from a configuration.

:func:`build_rig` turns a :class:`~labgyro.rig_config.RigConfig` into a :class:`Rig`,
each instrument made by its kind (:mod:`labgyro.instruments`): hardware drivers on their
ports, or the simulated rig (one :class:`World`, the serial instruments' byte simulators
served on pseudo-terminals or loopback TCP, its DAQ and shaker's analog output behind a
simulated nidaqmx library, so that the *real* drivers run), or a replayed DAQ. Protocols
get a Rig and cannot tell which it is.

The Rig owns safety: :meth:`Rig.safe_state` stops the table first, then sets the
generator to minimum, the shaker off and the DAQ stopped (the kinds' safe-state order),
trying every instrument even when one fails, and raises one :class:`SafeStateError`
naming every failure. It is safe to call from any thread while a protocol runs. STOP
(:meth:`Rig.stop`) latches: the rig's :class:`MotionInhibit` is set before the first STO
byte, and from then every command that can move or energise something is refused before
a byte is sent, whoever sends it, until :meth:`Rig.release_stop`.

Every command reaches the event sink (:meth:`Rig.log_to`): serial instruments report
the bytes they exchange, the other instruments and the operator are logged as calls.
"""

import contextlib
import json
import math
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drivers.interfaces import (
    DAQ,
    FunctionGenerator,
    InstrumentError,
    LinkEvent,
    RateTable,
    SafeStateError,
    Shaker,
)
from drivers.transport import Exchange
from labgyro.clocks import WallClock, WorldClock
from labgyro.errors import InputError
from labgyro.instruments import ROLES, roles
from labgyro.instruments.base import Wiring
from labgyro.instruments.ni_daq import physical_channels
from labgyro.ledger import Ledger
from labgyro.operator import Operator, Prompt, SimulatedOperator
from labgyro.rig_config import RigConfig, load_rig_config
from labgyro.storage.schema import Event
from labgyro.wrappers import CommandPath, MotionInhibit, driver_class, unwrapped

__all__ = ["Rig", "RigClock", "build_rig", "hardware_instrument", "world_settings"]

EventSink = Callable[[Event], None]
RigClock = WallClock | WorldClock


# -- the rig -------------------------------------------------------------------------------


@dataclass(eq=False)
class Rig:
    """The instruments of one rig, its operator and clock; close it to release them.

    Attributes:
        config: what it was built from.
        table, generator, shaker, daq: the instruments (drivers.interfaces types).
        others: the instruments of plug-in roles, by section.
        operator: who does the steps done by hand.
        clock: the rig's time (wall time on hardware, world time on the simulated rig).
        world: the simulated world, or None (tests use it as the truth).
        links: where faults are injected, by name: the served simulators (``rate_table``,
            ``generator``) and the simulated NI card (``daq``); {} on hardware.
        powered_off: instruments the operator has confirmed switching off by hand (see
            :class:`Prompt`); the safe state does not command them.
        inhibit: STOP's latch.
        ledger: every command that passed through the rig and every reading, by
            instrument (:mod:`labgyro.ledger`): what the GUI and the run file show.
        horizon: on the simulated rig in virtual time, how far its DAQ may acquire.
        acquisition: the run's acquisition while it owns the DAQ (the safe state then
            leaves the DAQ to it: the run stops it as it ends), or None.
        link_listeners: told of every serial link lost and restored (the GUI).
    """

    config: RigConfig
    table: RateTable
    generator: FunctionGenerator
    shaker: Shaker
    daq: DAQ
    operator: Operator
    clock: RigClock
    world: Any = None
    links: dict[str, Any] = field(default_factory=dict)
    powered_off: set[str] = field(default_factory=set)
    inhibit: MotionInhibit = field(default_factory=lambda: MotionInhibit(tuple(ROLES)))
    ledger: Ledger = field(default_factory=lambda: Ledger({}, time.time))
    others: dict[str, Any] = field(default_factory=dict)
    horizon: Any = None
    acquisition: Any = None
    link_listeners: list[Callable[[LinkEvent], None]] = field(default_factory=list)
    _stack: contextlib.ExitStack = field(default_factory=contextlib.ExitStack)
    _sink: EventSink | None = None
    _waiter: Callable[[float], None] | None = None
    _refusing: threading.local = field(default_factory=threading.local)

    @property
    def backend(self) -> str:
        """hardware, simulated or replay."""
        return self.config.backend

    @property
    def limits(self):
        """The configured safety limits (:class:`~labgyro.rig_config.Limits`)."""
        return self.config.limits

    @property
    def stop_latched(self) -> bool:
        """Whether STOP is latched (energising commands are refused)."""
        return self.inhibit.latched

    @property
    def instruments(self) -> dict[str, Any]:
        """Every instrument by section (``table``, ...), in the safe state's order."""
        return {section: self.instrument(section) for section in self.config.instruments}

    def instrument(self, section: str) -> Any:
        """The instrument of ``section``: one of the four roles' or a plug-in role's."""
        return self.others[section] if section in self.others else getattr(self, section)

    @property
    def drivers(self) -> dict[str, str]:
        """The class behind each role, module path included (``labgyro run --json``)."""
        known = roles()
        return {known[name].name: driver_class(i) for name, i in self.instruments.items()}

    def stop(self, reason: str = "STOP pressed") -> None:
        """STOP: latch the inhibit, then the safe state (SafeStateError as safe_state)."""
        self.inhibit.latch(reason)
        self.log("rig", "stop()", reply=f"latched: {reason}")
        with self.ledger.acting_as("STOP"):
            self.safe_state()

    def release_stop(self) -> None:
        """The operator's Release STOP: every command is accepted again.

        The settings a reconnect held back while latched (the 1291BR's MXV and ACL, a
        generator's waveform and frequency) are sent now, through the rig.
        """
        if not self.inhibit.latched:
            return
        self.inhibit.release()
        self.log("rig", "release_stop()", reply="released by the operator")
        with self.ledger.acting_as("Release STOP (settings held back by a reconnect)"):
            for instrument in self.instruments.values():
                if getattr(unwrapped(instrument), "settings_pending", False):
                    instrument.restore_settings()
                    unwrapped(instrument).settings_pending = False

    def acting_as(self, who: str) -> contextlib.AbstractContextManager[None]:
        """A ``with`` block whose commands the ledger enters as ``who``'s (this thread)."""
        return self.ledger.acting_as(who)

    @contextlib.contextmanager
    def commands_refused(self, reason: str | None) -> Iterator[None]:
        """A ``with`` block in which this thread's commands are refused (``reason``: why), or
        allowed as usual with None. Reads and energy-removing commands still pass."""
        before = getattr(self._refusing, "reason", None)
        self._refusing.reason = reason
        try:
            yield
        finally:
            self._refusing.reason = before

    def refusal_reason(self) -> str | None:
        """Why this thread's commands are refused now (:meth:`commands_refused`), or None."""
        return getattr(self._refusing, "reason", None)

    def pacing(self) -> tuple[Callable[[int], None] | None, Callable[[], None] | None]:
        """How an acquisition of this rig's DAQ is paced: ``(demand, release)``.

        Hardware and real time: (None, None), the acquisition reads continuously. Virtual
        time (a :attr:`horizon`): ``demand(index)`` lets the world acquire up to the
        acquisition's sample ``index``; ``release()`` lets a waiting reader return when it
        stops. A replayed DAQ: ``demand`` only, its samples come as fast as they are asked.
        """
        if self.config.daq.backend == "replay":
            return (lambda index: None), None
        horizon = self.horizon
        if horizon is None:  # hardware, or the simulated rig in real time
            return None, None
        first = self.world.sample_index
        horizon.close_at(first)
        return (lambda index: horizon.allow(first + index)), horizon.open

    def wait_with(self, waiter: Callable[[float], None] | None) -> None:
        """Let rig time pass through ``waiter`` (a run's acquisition) from now, or by the clock."""
        self._waiter = waiter

    def wait(self, seconds: float) -> None:
        """Let ``seconds`` of rig time pass (the simulated operator's response time)."""
        if self._waiter is not None:
            self._waiter(seconds)
        elif not self.clock.virtual:
            time.sleep(seconds)

    def log_to(self, sink: EventSink | None) -> None:
        """Send every command from now on to ``sink`` (a run's event log), or nowhere."""
        self._sink = sink

    def log(
        self,
        instrument: str,
        command: str,
        *,
        reply: str | None = None,
        error: str | None = None,
        sent: float | None = None,
    ) -> None:
        """Log one command of ``instrument`` (and its reply or error) to the current sink."""
        sink = self._sink
        if sink is None:
            return
        now = self.clock.now()
        sink(Event(now if sent is None else sent, instrument, command, reply, now, error))

    def on_exchange(self, exchange: Exchange) -> None:
        """A serial transport's ``on_exchange``: the bytes go to the event log."""
        sink = self._sink
        if sink is not None:
            sink(Event.from_exchange(exchange))

    def on_link(self, event: LinkEvent) -> None:
        """A serial link was lost or restored: logged, STOP latched if it may be moving.

        A table whose link went down mid-motion cannot be stopped until the link is back;
        the latch refuses every energising command meanwhile, and the driver's first
        command on the reopened port is STO.
        """
        if event.state == "lost" and event.may_be_moving:
            self.inhibit.latch(f"{event.instrument}: link lost while it may be moving")
        self.log("rig", f"link {event.state}", reply=f"{event.instrument}: {event.detail}")
        if event.state == "reconnected":
            self._enter_restoration(event.instrument)
        for listener in list(self.link_listeners):
            listener(event)

    def _enter_restoration(self, instrument: str) -> None:
        """The ledger's entry of what a driver sent on its reopened port (not through the rig)."""
        for section, wrapped in self.instruments.items():
            driver = unwrapped(wrapped)
            if getattr(getattr(driver, "transport", None), "instrument", None) != instrument:
                continue
            with self.ledger.acting_as("reconnect"):
                done = ("restore_safety",) + (
                    () if getattr(driver, "settings_pending", False) else ("restore_settings",)
                )
                for method in done:
                    self.ledger.settle(self.ledger.commanded(section, method, {}), "done")

    def release(self) -> None:
        """Release every port, task and simulator without commanding anything (rig check)."""
        self._stack.close()

    def ask(self, prompt: Prompt) -> bool:
        """Ask the operator; the prompt (with its safety note, if any) and the answer are logged."""
        sent = self.clock.now()
        answer = self.operator.ask(prompt)
        if answer:
            self.powered_off |= set(prompt.action.get("power_off", ()))
            self.powered_off -= set(prompt.action.get("power_on", ()))
        self.log(
            "operator",
            json.dumps(
                {"title": prompt.title, "instruction": prompt.instruction}
                | ({"safety": prompt.safety} if prompt.safety else {})
            ),
            reply="confirmed" if answer else "declined",
            sent=sent,
        )
        return answer

    def safe_state(self) -> None:
        """Table stopped, generator at minimum, shaker off, DAQ stopped: all tried, in order.

        Instruments the operator has switched off by hand (:attr:`powered_off`) are not
        commanded. Raises one SafeStateError naming every instrument that did not reach
        its safe state.
        """
        failures: list[InstrumentError | Exception] = []
        with self.ledger.acting_as(f"safe state ({self.ledger.actor})"):
            self._reach_safe_states(failures)
        self.log(
            "rig",
            "safe_state()",
            reply="reached" if not failures else None,
            error="; ".join(map(str, failures)) or None,
        )
        if failures:
            raise SafeStateError(
                "rig",
                "safe_state",
                "NOT EVERY INSTRUMENT REACHED ITS SAFE STATE: "
                + "; ".join(str(failure) for failure in failures),
                "use the emergency brake knob on the 1291BR controller, switch the amplifier "
                "and the PA5100 off by hand, then check the cables and ports",
            )

    def _reach_safe_states(self, failures: list[InstrumentError | Exception]) -> None:
        for name, instrument in self.instruments.items():
            if name in self.powered_off:
                self.log("rig", f"{name}.safe_state()", reply="skipped: powered off by hand")
                continue
            if name == "daq" and self.acquisition is not None:
                self.log("rig", "daq.safe_state()", reply="left to its acquisition, which stops it")
                continue
            try:
                with self.inhibit.gates[name]:  # a command in flight ends first
                    instrument.safe_state()
            except Exception as error:
                failures.append(error)

    def close(self) -> None:
        """Safe state, then release every port, task and simulator (even if that fails).

        The safe state is reached once, here; the instruments are then only released.
        """
        try:
            self.safe_state()
        finally:
            self._stack.close()

    def __enter__(self) -> "Rig":
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def _tracked(stack: contextlib.ExitStack, instrument: Any) -> Any:
    """``instrument``, released when ``stack`` closes (after the rig's own safe state).

    A serial instrument only has its port closed: :meth:`Rig.close` has already made it
    safe (or left it alone, switched off by hand), and a second STO to a controller that
    is off would only wait for its timeout. An instrument set by hand is left alone (its
    close would ask the operator again); any other is closed.
    """

    def release() -> None:
        transport = getattr(instrument, "transport", None)
        with contextlib.suppress(Exception):
            if transport is not None:
                transport.close()
            elif not getattr(instrument, "asked_by_hand", False):
                instrument.close()

    stack.callback(release)
    return instrument


def build_rig(
    config: RigConfig | Path | str | None = None, *, operator: Operator | None = None
) -> Rig:
    """The rig of ``config`` (a RigConfig, a file, or None for the simulated rig).

    ``operator`` shows prompts (the CLI's terminal, the GUI's dialogs); the simulated rig
    does the prompted step itself after the operator (if any) confirms.
    """
    if not isinstance(config, RigConfig):
        config = load_rig_config(config)
    if config.simulated:
        return _simulated_rig(config, operator)
    if operator is None:
        raise InputError(
            "a hardware rig needs an operator for the steps done by hand (run it from the CLI "
            "or the GUI)"
        )
    return _hardware_rig(config, operator)


def world_settings(config: RigConfig):
    """The simulated world of ``config``: its ring, probes, generator, shaker and seed."""
    from sim_backends.config import (
        ExcitationSettings,
        GeneratorSettings,
        ProbeSettings,
        RigSettings,
        RingSettings,
        ShakerSettings,
        TableSettings,
    )

    simulation = config.simulation
    gains = dict(simulation.probe_gains)
    probes = tuple(
        ProbeSettings(
            channel.name,
            channel.angle,
            sensitivity=channel.sensitivity * gains.get(channel.name, 1.0),
            offset=channel.offset,
            noise=simulation.probe_noise,
        )
        for channel in config.daq.channels
        if channel.name != "excitation"
    )
    generator = config.kind("generator").world
    return RigSettings(
        ring=RingSettings(
            frequency_hz=simulation.ring_frequency,
            damping_ratio=simulation.damping_ratio,
            point_mass_fraction=simulation.point_mass_fraction,
            point_mass_angle=simulation.point_mass_angle,
            point_mass_share=simulation.point_mass_share,
        ),
        excitation=ExcitationSettings(amplifier_gain=config.amplifier_gain),
        probes=probes,
        table=TableSettings(max_rate=math.radians(500.0)),
        generator=GeneratorSettings(**(generator(config) if generator is not None else {})),
        shaker=ShakerSettings(
            coupling_gain=simulation.shaker_coupling, max_level=config.limits.max_shaker_level
        ),
        sample_rate=config.daq.rate,
        seed=simulation.seed,
    )


def _simulated_rig(config: RigConfig, display: Operator | None) -> Rig:
    from drivers.ni_daq import NidaqmxApi
    from sim_backends.nidaqmx_sim import Horizon, SimulatedNidaqmx
    from sim_backends.serve import serve_rig
    from sim_backends.world import FastClock, RealTimeClock, World

    for section, instrument in config.instruments.items():
        if getattr(instrument, "backend", "simulated") == "hardware":
            raise InputError(
                f"rig configuration {config.source}: {section}.backend 'hardware' cannot be "
                "mixed with simulated instruments (the simulated rig is one world)"
            )
    speed = config.simulation.speed
    world = World(world_settings(config), clock=RealTimeClock(speed) if speed else FastClock())
    serial = {s: config.kind(s) for s in config.instruments if config.kind(s).serial}
    stack = contextlib.ExitStack()
    try:
        pty = config.simulation.link == "pty"
        # Stable paths to the pseudo-terminals, as a USB adapter's by-id path.
        links = Path(stack.enter_context(tempfile.TemporaryDirectory())) if pty else None
        served = stack.enter_context(
            serve_rig(
                world,
                {roles()[s].name: kind.simulator(world, config) for s, kind in serial.items()},
                tcp_port=None if pty else 0,
                speed=None,
                link_folder=links,
            )
        )
        clock, relay = WorldClock(world), _ExchangeRelay()
        horizon = None if speed else Horizon()
        card = SimulatedNidaqmx(
            world,
            {physical: channel.name for physical, channel in physical_channels(config)},
            ao_channel=config.shaker.output_channel,
            horizon=horizon,
            lock=served.lock,
            terminal_configurations=config.simulation.daq.terminal_configurations,
            max_input_range=config.simulation.daq.max_input_range,
        )
        api = NidaqmxApi(task=card.task, multi_channel_reader=card.multi_channel_reader)
        operator = SimulatedOperator(
            world,
            served.lock,
            display,
            response_time=config.simulation.operator_response_time,
        )

        def opened(section: str) -> Any:
            wiring = Wiring(
                port=served.addresses.get(roles()[section].name, ""),
                clock=clock.now,
                on_exchange=relay.on_exchange,
                on_link=relay.on_link,
                nidaqmx=api,
            )
            return _tracked(stack, config.kind(section).simulated(config, wiring))

        rig = _rig(
            config,
            {section: opened(section) for section in config.instruments},
            operator=operator,
            clock=clock,
            world=world,
            links={**served.links, "daq": card},
            horizon=horizon if config.daq.backend != "replay" else None,
            _stack=stack,
        )
        relay.rig, operator.wait = rig, rig.wait
        return _wrapped(rig)
    except BaseException:
        stack.close()
        raise


def _rig(config: RigConfig, instruments: dict[str, Any], **rest: Any) -> Rig:
    """The Rig of ``instruments`` by section: the four roles' as fields, plug-ins' as others."""
    core = {section: instruments[section] for section in ROLES}
    others = {section: i for section, i in instruments.items() if section not in ROLES}
    inhibit = MotionInhibit(tuple(instruments))
    known = roles()
    ledger = Ledger({section: known[section].fold for section in instruments}, rest["clock"].now)
    return Rig(config, **core, **rest, others=others, inhibit=inhibit, ledger=ledger)


def _wrapped(rig: Rig) -> Rig:
    """``rig`` with every instrument behind its :class:`CommandPath` (latch, limits, ledger).

    A serial driver holds back the settings of a reconnect while STOP is latched.
    """
    known = roles()
    for section in rig.config.instruments:
        instrument = rig.instrument(section)
        if hasattr(instrument, "inhibit"):
            instrument.inhibit = rig.inhibit
        path = CommandPath(instrument, section, known[section], rig)
        if section in rig.others:
            rig.others[section] = path
        else:
            setattr(rig, section, path)
    return rig


class _ExchangeRelay:
    """A transport's ``on_exchange`` and ``on_link`` before its rig exists: to :attr:`rig`."""

    rig: Rig | None = None

    def on_exchange(self, exchange: Exchange) -> None:
        if self.rig is not None:
            self.rig.on_exchange(exchange)

    def on_link(self, event: LinkEvent) -> None:
        if self.rig is not None:
            self.rig.on_link(event)


def hardware_instrument(
    config: RigConfig,
    section: str,
    on_exchange: Callable[[Exchange], None] | None = None,
    on_link: Callable[[LinkEvent], None] | None = None,
    ask: Callable[[Prompt], bool] | None = None,
) -> Any:
    """The hardware instrument of ``section`` (``table``, ``generator``, ``shaker``, ``daq``).

    Serial instruments are opened on their port (CommunicationError if it cannot be);
    the DAQ and the shaker touch their device only when used.
    """
    instrument = config.instruments[section]
    wiring = Wiring(
        port=getattr(instrument, "port", ""), on_exchange=on_exchange, on_link=on_link, ask=ask
    )
    return config.kind(section).hardware(config, wiring)


def _hardware_rig(config: RigConfig, operator: Operator) -> Rig:
    stack, relay = contextlib.ExitStack(), _ExchangeRelay()
    rig: Rig | None = None

    def ask(prompt: Prompt) -> bool:
        return rig is not None and rig.ask(prompt)

    try:
        instruments = {
            section: _tracked(
                stack, hardware_instrument(config, section, relay.on_exchange, relay.on_link, ask)
            )
            for section in config.instruments
        }
        rig = _rig(config, instruments, operator=operator, clock=WallClock(), _stack=stack)
        relay.rig = rig
        return _wrapped(rig)
    except BaseException:
        stack.close()
        raise
