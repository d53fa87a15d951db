"""A DAQ on the simulated rig: reading a block advances the world's clock by that block.

Channels are the world's probes (calibrated to m with the probes' true sensitivity and
offset unless other channels are given) and the excitation reference (the generator's
output, V). Blocks are gap-free: a block's samples are the world's next samples, and
``start_index`` counts from :meth:`SimulatedDAQ.start`. Time is the world's: a read
never waits on wall time unless the world's clock paces it. A channel with an input
range reads its voltage clipped to that range, as the NI card does.
"""

import contextlib

import numpy as np

from drivers.interfaces import Block, Channel, DataLossError, InterlockError
from labgyro.errors import InputError
from sim_backends.world import EXCITATION_CHANNEL, World

MODEL = "simulated DAQ"


def world_channels(world: World) -> tuple[Channel, ...]:
    """The world's probes as channels in m (true sensitivity and offset), then the excitation."""
    probes = tuple(
        Channel(probe.name, "m", probe.sensitivity, probe.offset) for probe in world.settings.probes
    )
    return (*probes, Channel(EXCITATION_CHANNEL, "V"))


class SimulatedDAQ:
    """drivers.interfaces.DAQ on a :class:`World`: ``samples_per_block`` samples per block."""

    def __init__(
        self,
        world: World,
        *,
        channels: tuple[Channel, ...] | None = None,
        samples_per_block: int = 100,
        name: str = MODEL,
        lock: contextlib.AbstractContextManager | None = None,
    ) -> None:
        """``lock``: held while the world advances (a served rig's lock)."""
        self.world = world
        self._lock = lock or contextlib.nullcontext()
        self.name = name
        self._channels = world_channels(world) if channels is None else tuple(channels)
        #: Per column: offset (V), sensitivity (V/unit) and input range (V, inf if unknown).
        self._calibration = np.array(
            [
                (channel.offset, channel.sensitivity, channel.input_range or np.inf)
                for channel in self._channels
            ]
        ).T
        self._clipped = bool(np.isfinite(self._calibration[2]).any())
        self._units = tuple(channel.unit for channel in self._channels)
        names = tuple(channel.name for channel in self._channels)
        if names != world.channels:
            raise InputError(f"DAQ channels {names} must be the world's channels {world.channels}")
        if not (isinstance(samples_per_block, int) and samples_per_block >= 1):
            raise InputError(f"samples per block {samples_per_block!r} must be an integer >= 1")
        self.samples_per_block = samples_per_block
        self._first: int | None = None
        self._overflow_pending = False

    @property
    def channels(self) -> tuple[Channel, ...]:
        """The channels, in column order."""
        return self._channels

    @property
    def rate(self) -> float:
        """Sample rate, Hz (the world's)."""
        return self.world.settings.sample_rate

    @property
    def acquiring(self) -> bool:
        """Started and not stopped."""
        return self._first is not None

    def inject_overflow(self) -> None:
        """Fault hook: the next read loses its block, stops and raises DataLossError."""
        self._overflow_pending = True

    def start(self) -> None:
        """Start acquiring at the world's next sample (index 0 of the acquisition)."""
        if self.acquiring:
            raise InterlockError(self.name, "start", "already acquiring", "call stop() first")
        self._first = self._expected = self.world.sample_index
        self._overflow_pending = False

    def read_block(self, timeout: float | None = None) -> Block:
        """The next block; ``timeout`` is accepted and unused (virtual time never stalls).

        Raises InterlockError when not acquiring, DataLossError on an injected overflow or
        when the world was advanced by someone else since the last block (a gap).
        """
        if not self.acquiring:
            raise InterlockError(self.name, "read_block", "not acquiring", "call start() first")
        # A real-time world is waited for before the lock is taken, so that a command
        # from another thread (a STOP) never waits behind the block coming due.
        self.world.clock.pace((self.world.sample_index + self.samples_per_block) / self.rate)
        with self._lock:
            if self.world.sample_index != self._expected:
                lost = self.world.sample_index - self._expected
                self._lose(f"{lost} samples were taken from the world outside the acquisition")
            samples = self.world.advance_samples(self.samples_per_block)
        if self._overflow_pending:
            self._lose(f"buffer overflow (injected): block at sample {samples.start_index} lost")
        self._expected = self.world.sample_index
        offsets, sensitivities, limits = self._calibration
        volts = self._volts_at_the_inputs(samples.volts)
        if self._clipped:
            volts = np.minimum(volts, limits)
            np.maximum(volts, -limits, out=volts)
        volts = volts - offsets
        volts /= sensitivities
        return Block(
            start_index=samples.start_index - self._first,
            rate=samples.rate,
            channels=samples.channels,
            units=self._units,
            data=volts,
        )

    def _volts_at_the_inputs(self, volts: np.ndarray) -> np.ndarray:
        """The world's (samples x channels) volts as they reach the DAQ's inputs, V."""
        return volts

    def stop(self) -> None:
        """Stop acquiring."""
        self._first = None

    def safe_state(self) -> None:
        """The DAQ's safe state: stopped."""
        self.stop()

    def close(self) -> None:
        """Stop."""
        self.stop()

    def _lose(self, problem: str) -> None:
        self.stop()
        self._overflow_pending = False
        raise DataLossError(
            self.name, "read_block", problem, "start a new acquisition; the record has a gap"
        )
