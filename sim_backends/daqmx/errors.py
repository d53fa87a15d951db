"""DAQmx's errors as the simulated driver raises them, and the one for what it does not model.

The device and task code raise :class:`DeviceError` (a status code of
``nidaqmx.error_codes.DAQmxErrors`` and a message); the interpreter turns it into the
exception the real library raises for the same C call: ``DaqReadError`` from a read,
``DaqWriteError`` from a write, ``DaqError`` otherwise. The text ends as NI's extended
error information does, with ``Task Name: ...`` and ``Status Code: ...``.
"""

import nidaqmx.errors
from nidaqmx.error_codes import DAQmxErrors

from sim_backends.daqmx.client import NOT_MODELLED


class DeviceError(Exception):
    """A DAQmx status code with its message, before the library's exception class is chosen."""

    def __init__(self, code: DAQmxErrors, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message
        #: Samples per channel a failed read delivered before it failed.
        self.read = 0


def not_modelled(
    what: str, code: DAQmxErrors = DAQmxErrors.ATTRIBUTE_NOT_SUPPORTED_IN_TASK_CONTEXT
):
    """The DeviceError for ``what`` (a property, a value, a function) that is not modelled."""
    return DeviceError(code, f"{what}: {NOT_MODELLED} (manuals/simulators.md lists what is)")


def library_error(
    error: DeviceError, task_name: str, *, read: int | None = None, written: int | None = None
) -> nidaqmx.errors.DaqError:
    """The nidaqmx exception of ``error``: a read's, a write's (with their counts) or plain.

    nidaqmx's own constructor adds ``Task Name: ...`` and ``Status Code: ...`` to the text.
    """
    code = error.code.value
    if read is not None:
        return nidaqmx.errors.DaqReadError(error.message, code, read, task_name)
    if written is not None:
        return nidaqmx.errors.DaqWriteError(error.message, code, written, task_name)
    return nidaqmx.errors.DaqError(error.message, code, task_name)
