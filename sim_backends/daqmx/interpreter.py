"""The NI-DAQmx C API on the simulated card: an interpreter for nidaqmx-python's own classes.

nidaqmx-python (``Task``, its channel collections and channel objects, ``Timing``,
``InStream``, the stream readers and writers, ``System``, the errors) is a Python layer
over the NI-DAQmx C library, reached through an *interpreter* (``nidaqmx._base_interpreter.
BaseInterpreter``: one method per C function, ``read_analog_f64``, ``get_read_attribute_
uint32``, ...). :class:`SimulatedInterpreter` implements those methods on a
:class:`~sim_backends.daqmx.device.SimulatedDevice`, so the real library runs unchanged on
the simulated card: its signatures, defaults, return shapes and error classes are the
library's own, and only the driver under it is simulated.

Every C function the simulator does not model raises ``DaqError`` -209876 saying so (and
naming the nidaqmx method that called it); every property it does not model raises
-200452 (:mod:`sim_backends.daqmx.attributes`). Nothing unmodelled passes in silence.
"""

import functools
import itertools
import threading
from collections.abc import Callable
from typing import Any

import numpy as np
from nidaqmx._base_interpreter import BaseInterpreter
from nidaqmx.constants import EveryNSamplesEventType, TaskMode, VoltageUnits
from nidaqmx.error_codes import DAQmxErrors
from nidaqmx.types import DriverVersion
from nidaqmx.utils import flatten_channel_string

from sim_backends.daqmx import attributes
from sim_backends.daqmx.client import EventHandler, caller
from sim_backends.daqmx.device import SimulatedDevice
from sim_backends.daqmx.errors import NOT_MODELLED, DeviceError, library_error, not_modelled
from sim_backends.daqmx.task import SimTask


def _c_call(kind: str = "") -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """A C function: DeviceError becomes the library's exception (a read's, a write's)."""

    def wrap(method: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(method)
        def call(self: "SimulatedInterpreter", *args: Any) -> Any:
            try:
                return method(self, *args)
            except DeviceError as error:
                task = self.tasks.get(args[0]) if args and isinstance(args[0], int) else None
                name = task.name if task is not None else ""
                where = caller()
                if NOT_MODELLED in error.message and where:
                    error.message = f"{where}: {error.message}"
                if kind == "read":
                    raise library_error(error, name, read=error.read) from None
                if kind == "write":
                    raise library_error(error, name, written=0) from None
                raise library_error(error, name) from None

        return call

    return wrap


class SimulatedInterpreter(BaseInterpreter):
    """The C API of NI-DAQmx with one simulated card (``device``) behind it."""

    def __init__(self, device: SimulatedDevice) -> None:
        self.device = device
        self.tasks: dict[int, SimTask] = {}
        self._handles = itertools.count(1)
        self._unnamed = itertools.count(0)
        self._lock = threading.Lock()
        self._last_created: list[str] = []

    @property
    def driver_version(self) -> DriverVersion:
        """The simulated driver's version (:data:`attributes.DRIVER_VERSION`)."""
        return DriverVersion(*attributes.DRIVER_VERSION)

    def hash_task_handle(self, task_handle: Any) -> int:
        """A task handle's hash (handles are integers here)."""
        return hash(task_handle)

    def get_error_string(self, error_code: int) -> str:
        """The name of a status code."""
        try:
            return DAQmxErrors(error_code).name
        except ValueError:
            return f"status code {error_code}"

    def _task(self, handle: Any) -> SimTask:
        task = self.tasks.get(handle) if isinstance(handle, int) else None
        if task is None:
            raise DeviceError(
                DAQmxErrors.INVALID_TASK, "Task specified is invalid or does not exist (closed?)"
            )
        return task

    # -- tasks ------------------------------------------------------------------------------------

    @_c_call()
    def create_task(self, session_name: str) -> tuple[int, bool]:
        """DAQmxCreateTask: a new task (an empty name becomes ``_unnamedTask<N>``)."""
        with self._lock:
            if any(t.name == session_name for t in self.tasks.values()) and session_name:
                raise DeviceError(
                    DAQmxErrors.DUPLICATE_TASK,
                    f"Task name specified conflicts with an existing task name: {session_name!r}",
                )
            name = session_name or f"_unnamedTask<{next(self._unnamed)}>"
            handle = next(self._handles)
            self.tasks[handle] = SimTask(handle, name, self.device)
        return handle, True

    @_c_call()
    def clear_task(self, task: int) -> None:
        """DAQmxClearTask: stop and forget the task."""
        found = self._task(task)
        found.stop()
        with self._lock:
            self.tasks.pop(task, None)

    @_c_call()
    def start_task(self, task: int) -> None:
        """DAQmxStartTask."""
        self._task(task).start()

    @_c_call()
    def stop_task(self, task: int) -> None:
        """DAQmxStopTask."""
        self._task(task).stop()

    @_c_call()
    def task_control(self, task: int, action: int) -> None:
        """DAQmxTaskControl: start, stop and abort act; verify, commit, reserve check and
        hold nothing more here (the simulated card reserves at start)."""
        found, mode = self._task(task), TaskMode(action)
        if mode is TaskMode.TASK_START:
            found.start()
        elif mode in (TaskMode.TASK_STOP, TaskMode.TASK_ABORT, TaskMode.TASK_UNRESERVE):
            found.stop()
        elif not found.channels:
            raise DeviceError(
                DAQmxErrors.CAN_NOT_PERFORM_OP_WHEN_NO_CHANS_IN_TASK,
                "Specified operation cannot be performed when there are no channels in the task",
            )

    @_c_call()
    def is_task_done(self, task: int) -> bool:
        """DAQmxIsTaskDone."""
        return self._task(task).is_done()

    @_c_call()
    def wait_until_task_done(self, task: int, time_to_wait: float) -> None:
        """DAQmxWaitUntilTaskDone (wall time; -1 waits for ever)."""
        self._task(task).wait_until_done(time_to_wait)

    def stop_and_clear(self, handles: list[int]) -> None:
        """Clear these tasks (a client that went away), stopping the running ones."""
        for handle in handles:
            found = self.tasks.get(handle)
            if found is not None:
                found.stop()
                with self._lock:
                    self.tasks.pop(handle, None)

    @_c_call()
    def reset_device(self, device_name: str) -> None:
        """DAQmxResetDevice: every task on the device is stopped."""
        self.device.check_device(device_name)
        for found in list(self.tasks.values()):
            if any(c.physical.split("/")[0] == device_name for c in found.channels):
                found.stop()

    @_c_call()
    def self_test_device(self, device_name: str) -> None:
        """DAQmxSelfTestDevice: the simulated card always passes."""
        self.device.check_device(device_name)

    # -- channels ---------------------------------------------------------------------------------

    @_c_call()
    def create_ai_voltage_chan(
        self,
        task: int,
        physical_channel: str,
        name_to_assign_to_channel: str,
        terminal_config: int,
        min_val: float,
        max_val: float,
        units: int,
        custom_scale_name: str,
    ) -> None:
        """DAQmxCreateAIVoltageChan, volts only."""
        _volts_only(units, custom_scale_name)
        found = self._task(task)
        found.add_input(
            physical_channel, name_to_assign_to_channel, terminal_config, min_val, max_val
        )
        self._last_created = found.last_created

    @_c_call()
    def create_ao_voltage_chan(
        self,
        task: int,
        physical_channel: str,
        name_to_assign_to_channel: str,
        min_val: float,
        max_val: float,
        units: int,
        custom_scale_name: str,
    ) -> None:
        """DAQmxCreateAOVoltageChan, volts only."""
        _volts_only(units, custom_scale_name)
        found = self._task(task)
        found.add_output(physical_channel, name_to_assign_to_channel, min_val, max_val)
        self._last_created = found.last_created

    def internal_get_last_created_chan(self) -> str:
        """The virtual channels the last channel creation made (flattened)."""
        return flatten_channel_string(self._last_created)

    # -- timing -----------------------------------------------------------------------------------

    @_c_call()
    def cfg_samp_clk_timing(
        self,
        task: int,
        rate: float,
        source: str,
        active_edge: int,
        sample_mode: int,
        samps_per_chan: int,
    ) -> None:
        """DAQmxCfgSampClkTiming."""
        self._task(task).set_timing(rate, source, sample_mode, samps_per_chan, active_edge)

    # -- reading and writing ----------------------------------------------------------------------

    @_c_call("read")
    def read_analog_f64(
        self, task: int, num_samps_per_chan: int, timeout: float, fill_mode: int, read_array: Any
    ) -> tuple[Any, int]:
        """DAQmxReadAnalogF64 into ``read_array``."""
        return read_array, self._task(task).read(num_samps_per_chan, timeout, fill_mode, read_array)

    @_c_call("read")
    def read_analog_scalar_f64(self, task: int, timeout: float) -> float:
        """DAQmxReadAnalogScalarF64: one sample of a one-channel task."""
        found = self._task(task)
        if len(found.read_channels()) != 1:
            raise DeviceError(
                DAQmxErrors.ONE_CHAN_READ_FOR_MULTI_CHAN_TASK,
                f"a scalar read of a task with {len(found.read_channels())} channels",
            )
        value = np.zeros(1)
        found.read(1, timeout, 0, value)
        return float(value[0])

    @_c_call("write")
    def write_analog_f64(
        self,
        task: int,
        num_samps_per_chan: int,
        auto_start: bool,
        timeout: float,
        data_layout: int,
        write_array: Any,
    ) -> int:
        """DAQmxWriteAnalogF64."""
        return self._task(task).write(
            num_samps_per_chan, bool(auto_start), data_layout, write_array
        )

    @_c_call("write")
    def write_analog_scalar_f64(
        self, task: int, auto_start: bool, timeout: float, value: float
    ) -> None:
        """DAQmxWriteAnalogScalarF64: one value on a one-channel task."""
        self._task(task).write(1, bool(auto_start), 0, np.array([value], dtype=float))

    # -- events -----------------------------------------------------------------------------------

    @_c_call()
    def register_every_n_samples_event(
        self,
        task: int,
        every_n_samples_event_type: int,
        n_samples: int,
        options: int,
        callback_function: Callable[..., Any],
        callback_data: Any,
    ) -> EventHandler:
        """DAQmxRegisterEveryNSamplesEvent, acquired into the buffer only."""
        found = self._task(task)
        if EveryNSamplesEventType(every_n_samples_event_type) is not (
            EveryNSamplesEventType.ACQUIRED_INTO_BUFFER
        ):
            raise not_modelled("every-N-samples-transferred-from-buffer events")
        if found.every_n is not None:
            raise DeviceError(
                DAQmxErrors.EVERY_N_SAMPS_ACQ_INTO_BUFFER_EVENT_ALREADY_REGISTERED,
                "an every-N-samples-acquired-into-buffer event is registered already",
            )
        if n_samples < 1:
            raise DeviceError(
                DAQmxErrors.EVERY_N_SAMPS_EVENT_INTERVAL_ZERO_NOT_SUPPORTED,
                f"every-N-samples interval {n_samples} must be >= 1",
            )
        found.check_not_running("registering an event")
        if found.device.horizon is not None:
            raise not_modelled("events on a virtual-time world (the simulated rig at speed 0)")
        found.every_n = (int(n_samples), callback_function, callback_data)
        return EventHandler()

    @_c_call()
    def unregister_every_n_samples_event(self, task: int, every_n_samples_event_type: int) -> None:
        """Unregister the every-N-samples event."""
        self._task(task).every_n = None

    @_c_call()
    def register_done_event(
        self, task: int, options: int, callback_function: Callable[..., Any], callback_data: Any
    ) -> EventHandler:
        """DAQmxRegisterDoneEvent: called when a finite task is done."""
        found = self._task(task)
        if found.on_done is not None:
            raise DeviceError(
                DAQmxErrors.DONE_EVENT_ALREADY_REGISTERED, "a done event is registered already"
            )
        found.check_not_running("registering an event")
        found.on_done = (callback_function, callback_data)
        return EventHandler()

    @_c_call()
    def unregister_done_event(self, task: int) -> None:
        """Unregister the done event."""
        self._task(task).on_done = None

    # -- properties -------------------------------------------------------------------------------

    @_c_call()
    def _get_channel(self, task: int, channel: str, attribute: int) -> Any:
        return attributes.get_channel_attribute(self._task(task), channel, attribute)

    @_c_call()
    def _set_channel(self, task: int, channel: str, attribute: int, value: Any) -> None:
        attributes.set_channel_attribute(self._task(task), channel, attribute, value)

    @_c_call()
    def _get_device(self, device_name: str, attribute: int) -> Any:
        self.device.check_device(device_name)
        return attributes.get_attribute(self.device, "device", attribute, device_name)

    @_c_call()
    def _get_physical(self, physical_channel: str, attribute: int) -> Any:
        self.device.check_device(physical_channel.split("/")[0])
        return attributes.get_attribute(self.device, "physical", attribute, physical_channel)

    @_c_call()
    def _get_system(self, attribute: int) -> Any:
        return attributes.get_attribute(self.device, "system", attribute)


def _volts_only(units: int, custom_scale_name: str) -> None:
    if units != VoltageUnits.VOLTS.value or custom_scale_name:
        raise not_modelled(
            "custom scales (units other than volts)", DAQmxErrors.INVALID_ATTRIBUTE_VALUE
        )


_TYPED = ("bool", "double", "int32", "string", "uint32", "uint64", "double_array")


def _bind_properties(cls: type) -> None:
    """The typed property functions of each scope the simulator answers, bound by name."""
    for kind in _TYPED:
        for scope in ("task", "timing", "read", "write", "buffer"):
            for verb in ("get", "set"):
                name = f"{verb}_{scope}_attribute_{kind}"
                if name in BaseInterpreter.__abstractmethods__:
                    setattr(cls, name, _scoped(verb, scope))
        for verb, target in (("get", "_get_channel"), ("set", "_set_channel")):
            name = f"{verb}_chan_attribute_{kind}"
            if name in BaseInterpreter.__abstractmethods__:
                setattr(cls, name, _alias(target))
        for name, target in ((f"get_device_attribute_{kind}", "_get_device"),
                             (f"get_physical_chan_attribute_{kind}", "_get_physical"),
                             (f"get_system_info_attribute_{kind}", "_get_system")):  # fmt: skip
            if name in BaseInterpreter.__abstractmethods__:
                setattr(cls, name, _alias(target))


def _scoped(verb: str, scope: str) -> Callable[..., Any]:
    if verb == "get":

        @_c_call()
        def get(self: SimulatedInterpreter, task: int, attribute: int) -> Any:
            return attributes.get_attribute(self._task(task), scope, attribute)

        return get

    @_c_call()
    def set_value(self: SimulatedInterpreter, task: int, attribute: int, value: Any) -> None:
        attributes.set_attribute(self._task(task), scope, attribute, value)

    return set_value


def _alias(target: str) -> Callable[..., Any]:
    def method(self: SimulatedInterpreter, *args: Any) -> Any:
        return getattr(self, target)(*args)

    return method


def _unmodelled(name: str) -> Callable[..., Any]:
    def method(self: SimulatedInterpreter, *args: Any, **kwargs: Any) -> Any:
        where = caller()
        error = not_modelled(
            f"{where + ' (' if where else ''}DAQmx function {name}{')' if where else ''}",
            DAQmxErrors.FUNCTION_NOT_SUPPORTED_FOR_DEVICE,
        )
        raise library_error(error, "")

    method.__name__ = name
    method.modelled = False  # type: ignore[attr-defined]
    return method


_bind_properties(SimulatedInterpreter)
for _name in sorted(SimulatedInterpreter.__abstractmethods__):
    if getattr(getattr(SimulatedInterpreter, _name), "__isabstractmethod__", False):
        setattr(SimulatedInterpreter, _name, _unmodelled(_name))
SimulatedInterpreter.__abstractmethods__ = frozenset()
