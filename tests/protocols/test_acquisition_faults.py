"""A stalled reader overflows the simulated DAQmx buffer; a slow disk runs out of budget.

Either way the run ends ``failed`` naming the cause and the remedy, the run file keeps
every sample acquired before it, and the rig is left safe. On virtual time a slow disk
is waited for instead.
"""

import dataclasses
import time

import h5py
import pytest

import protocols.base
from labgyro.rig import build_rig
from labgyro.storage.schema import RunStatus
from labgyro.storage.writer import RunWriter
from protocols.base import run_protocol
from protocols.registry import get_protocol
from protocols.session import RunControl
from tests.protocols.conftest import simulated_config
from tests.protocols.test_safety import assert_safe

SHORT_SWEEP = {"rates": "0", "sweep_time": "20", "tail": "2", "settle": "1"}


def _stored(path) -> int:
    with h5py.File(path, "r") as file:  # a reader that is not labgyro's
        return file["samples/data"].shape[0]


def test_a_stalled_reader_overflows_the_buffer_and_the_ni_driver_names_the_remedy(tmp_path):
    config = simulated_config(speed=10)
    config = dataclasses.replace(config, daq=dataclasses.replace(config.daq, buffer_samples=500))
    with build_rig(config) as rig:
        card = rig.links["daq"]
        control = RunControl()
        blocks = []

        def stall_after_twenty(block):
            blocks.append(block)
            if len(blocks) == 20:
                card.hold_reader(1.0)  # 10 s of rig time: 20 x the buffer

        control.on_block = stall_after_twenty
        outcome = run_protocol(
            get_protocol("frequency-sweep"), rig, SHORT_SWEEP, directory=tmp_path, control=control
        )
        assert_safe(rig)
    assert outcome.status is RunStatus.FAILED
    assert "DataLossError" in outcome.reason and "DAQmx -200279" in outcome.reason
    assert "raise daq.buffer_samples" in outcome.reason
    assert card.overflows == 1 and outcome.acquisition.overflows == 1
    # The driver's thread may have read a block or two ahead of the hold.
    assert _stored(outcome.run_file) == outcome.acquisition.samples
    assert 20 * 100 <= outcome.acquisition.samples <= 23 * 100


def _slow_disk(monkeypatch, seconds_per_block: float) -> list[int]:
    """Every block write takes ``seconds_per_block`` more; the bytes waiting, at each block."""
    monkeypatch.setattr(protocols.base, "WRITER_MEMORY_BUDGET", 64 << 10)
    write, reserve = RunWriter._write_block, RunWriter._reserve_memory
    waiting: list[int] = []

    def slow_disk(self, data):
        time.sleep(seconds_per_block)
        write(self, data)

    def counted(self, nbytes):
        reserve(self, nbytes)
        waiting.append(self._waiting_bytes)

    monkeypatch.setattr(RunWriter, "_write_block", slow_disk)
    monkeypatch.setattr(RunWriter, "_reserve_memory", counted)
    return waiting


def test_a_disk_slower_than_the_acquisition_fails_the_run_within_the_memory_budget(
    tmp_path, monkeypatch
):
    """In real time (here 20 x: a 100-sample block every 5 ms) the DAQ cannot wait."""
    _slow_disk(monkeypatch, 0.02)
    with build_rig(simulated_config(speed=20)) as rig:
        outcome = run_protocol(
            get_protocol("frequency-sweep"), rig, SHORT_SWEEP, directory=tmp_path
        )
        assert_safe(rig)
    assert outcome.status is RunStatus.FAILED
    assert "fell behind the acquisition" in outcome.reason
    assert "memory budget of 64.0 KiB" in outcome.reason
    assert _stored(outcome.run_file) == outcome.acquisition.samples > 0


def test_on_virtual_time_the_acquisition_waits_for_a_slow_disk_and_keeps_every_sample(
    tmp_path, monkeypatch
):
    """Nothing hurries a virtual-time rig: the pump reads on when half the budget is free."""
    waiting = _slow_disk(monkeypatch, 0.005)
    with build_rig(simulated_config()) as rig:
        outcome = run_protocol(
            get_protocol("frequency-sweep"), rig, SHORT_SWEEP, directory=tmp_path
        )
        assert_safe(rig)
    assert outcome.status is RunStatus.COMPLETE, outcome.reason
    block_bytes = 100 * 3 * 8  # 100 samples of the simulated rig's three channels
    assert len(waiting) == outcome.acquisition.blocks > 100
    assert max(waiting) <= (64 << 10) // 2 + block_bytes  # held at half the budget
    assert max(waiting) >= (64 << 10) // 2  # and the disk was behind: the wait was needed
    assert _stored(outcome.run_file) == outcome.acquisition.samples


@pytest.mark.parametrize("where", ["data source", "rig DAQ"])
def test_the_safe_state_runs_when_stopping_the_acquisition_raises(tmp_path, where):
    from drivers.interfaces import CommunicationError
    from protocols.stability_study import StabilityStudy

    failure = CommunicationError("DAQ", "stop", "the device vanished", "check the USB cable")
    with build_rig(simulated_config()) as rig:
        if where == "rig DAQ":
            daq = rig.daq._target
            stop = daq.stop

            def stop_once():
                daq.stop = stop
                stop()
                raise failure

            daq.stop = stop_once
            protocol, given = get_protocol("frequency-sweep"), SHORT_SWEEP
        else:

            class FailingStop(StabilityStudy):
                def data_source(self, values):
                    source = super().data_source(values)
                    stop = source.stop

                    def stop_then_fail():
                        stop()
                        raise failure

                    source.stop = stop_then_fail
                    return source

            protocol = FailingStop()
            given = {"zetas": "0.03", "path_steps": "3000", "path_time": "0.2ms"}
        rig.table.servo_on()
        rig.table.jog(1.0)  # moving when the run starts: the safe state must stop it
        outcome = run_protocol(protocol, rig, given, directory=tmp_path)
        assert_safe(rig)
    assert outcome.status is RunStatus.FAILED
    assert "stopping the acquisition failed" in outcome.reason
    assert "the device vanished" in outcome.reason
