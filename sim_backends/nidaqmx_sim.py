"""The simulated nidaqmx library the drivers run on: nidaqmx-python over a simulated card.

So that the real NI driver (:mod:`drivers.ni_daq`) and the shaker's analog-output
driver (:mod:`drivers.kcf_shaker`) run in every simulated run, :class:`SimulatedNidaqmx`
stands in for the two entry points ``drivers.ni_daq.NidaqmxApi`` holds: ``task(name)``
makes a real ``nidaqmx.Task`` and ``multi_channel_reader`` a real
``AnalogMultiChannelReader``, whose C calls go to the simulated driver
(:class:`sim_backends.daqmx.interpreter.SimulatedInterpreter`) on the simulated card
(:class:`sim_backends.daqmx.device.SimulatedDevice`, which documents the timing). A
user's own program reaches the same driver through ``labgyro sim run``
(:mod:`sim_backends.daqmx.server`): one implementation for both.
"""

from typing import Any

from nidaqmx.stream_readers import AnalogMultiChannelReader
from nidaqmx.task._task import _TaskAlternateConstructor

from sim_backends.daqmx.device import Horizon, SimulatedDevice
from sim_backends.daqmx.interpreter import SimulatedInterpreter
from sim_backends.world import World

__all__ = ["Horizon", "SimulatedNidaqmx"]


class SimulatedNidaqmx:
    """The simulated card and its driver; ``task`` and ``multi_channel_reader`` are nidaqmx's.

    ``ai_wiring``: physical channel (``Dev1/ai0``) -> world channel name. ``horizon``: on
    a virtual-time world, how far the rig lets acquisition run (None on a real-time
    world). The other keywords are the card's (:class:`SimulatedDevice`): ``ao_channel``
    (the output wired to the shaker's amplifier), ``lock`` (a served rig's),
    ``terminal_configurations`` and ``max_input_range`` (what its inputs take; anything
    else is refused with -200077), ``runner_fed`` (a runner advances the world and feeds
    the card: a served world).
    """

    def __init__(
        self,
        world: World,
        ai_wiring: dict[str, str],
        *,
        horizon: Horizon | None = None,
        **card: Any,
    ) -> None:
        self.device = SimulatedDevice(world, ai_wiring, horizon=horizon, **card)
        self.interpreter = SimulatedInterpreter(self.device)
        self.world, self.horizon = world, horizon

    # -- the library's entry points -----------------------------------------------------------

    def task(self, name: str = "") -> Any:
        """``nidaqmx.Task(name)`` on the simulated driver."""
        handle, close_on_exit = self.interpreter.create_task(name)
        return _TaskAlternateConstructor(handle, self.interpreter, close_on_exit)

    @staticmethod
    def multi_channel_reader(in_stream: Any) -> AnalogMultiChannelReader:
        """``AnalogMultiChannelReader(task.in_stream)``."""
        return AnalogMultiChannelReader(in_stream)

    # -- faults (out of band) and counters -------------------------------------------------------

    def inject_overflow(self) -> None:
        """The next read finds the buffer overflowed (-200279), as after a stalled reader."""
        self.device.inject_overflow()

    def hold_reader(self, seconds: float) -> None:
        """The next read first waits ``seconds`` of wall time: a reader that falls behind."""
        self.device.hold_reader(seconds)

    def saturate_probes(self, shift: float | None) -> None:
        """Add ``shift`` V to every probe's voltage (the gap drifts); None: no shift."""
        self.device.saturate_probes(shift)

    def clear(self) -> None:
        """End every fault."""
        self.device.clear()

    @property
    def faults(self) -> "SimulatedNidaqmx":
        """The card's faults are its own (as a served link's are ``link.faults``)."""
        return self

    @property
    def overflows(self) -> int:
        """Acquisitions that lost samples to a full buffer."""
        return self.device.overflows

    @property
    def samples_acquired(self) -> int:
        """Samples per channel the card took from the world."""
        return self.device.samples_acquired

    @property
    def probe_shift(self) -> float:
        """The probes' injected voltage shift, V."""
        return self.device.probe_shift
