"""The child's side of ``labgyro sim run``: nidaqmx's interpreter, talking to the parent.

:class:`RemoteInterpreter` is the interpreter nidaqmx-python uses in a program ``labgyro
sim run`` starts (the ``dropin/`` start-up hook installs it): each C call is one round
trip to the parent's simulated driver (:mod:`sim_backends.daqmx.server`), arrays go by
value and a read's array comes back filled; callbacks stay in the child and are called
on a thread of its own, as DAQmx's are, and those pending when the task stops are
dropped, as DAQmx drops them. This module imports no simulation (the child
loads nidaqmx, numpy and the standard library only).
"""

import os
import sys
import threading
import traceback
import uuid
from collections.abc import Callable
from multiprocessing.connection import Client, Connection
from typing import Any

import nidaqmx.errors
import numpy as np
from nidaqmx._base_interpreter import BaseEventHandler, BaseInterpreter
from nidaqmx.types import DriverVersion

from sim_backends.daqmx import wire

#: The environment variables that tell a child where the driver is: ``HOST:PORT``, the key.
ADDRESS_VARIABLE, KEY_VARIABLE = "LABGYRO_SIM_DAQMX", "LABGYRO_SIM_DAQMX_KEY"
#: How a refusal of something the simulator does not model reads (errors.NOT_MODELLED).
NOT_MODELLED = "not modelled by labgyro's simulated NI-DAQmx device"
_ERRORS = {
    cls.__name__: cls
    for cls in (nidaqmx.errors.DaqError, nidaqmx.errors.DaqReadError, nidaqmx.errors.DaqWriteError)
}


class EventHandler(BaseEventHandler):
    """What a ``register_*_event`` returns (nidaqmx closes it when the event is unregistered)."""

    __slots__ = ()

    def close(self) -> None:
        """Nothing to release: the callback lives with its task."""


def caller() -> str:
    """The nidaqmx method or property that made the current C call, e.g. ``InStream.offset``."""
    frame = sys._getframe(1)
    while frame is not None:
        module = frame.f_globals.get("__name__", "")
        if module.startswith("nidaqmx.") and not frame.f_code.co_name.startswith("_"):
            owner = frame.f_locals.get("self")
            prefix = f"{type(owner).__name__}." if owner is not None else ""
            return f"{prefix}{frame.f_code.co_name}"
        frame = frame.f_back
    return ""


class _Link:
    """The child's side: a pool of authenticated connections to the parent's driver."""

    def __init__(self, address: str, key: bytes) -> None:
        host, _, port = address.rpartition(":")
        self.address, self.key = (host, int(port)), key
        self.pid = os.getpid()
        self.session = uuid.uuid4().hex
        self._free: list[Connection] = []
        self._lock = threading.Lock()
        self.callbacks: dict[tuple[str, int], tuple[Callable[..., Any], Any]] = {}
        self.discarded: dict[int, int] = {}  # task -> events up to this number are dropped
        self._events: threading.Thread | None = None

    def connect(self, role: str) -> Connection:
        """A new connection of this process's session."""
        connection = Client(self.address, authkey=self.key)
        wire.send(connection, ("session", self.session, role))
        return connection

    def call(self, name: str, args: tuple) -> Any:
        """One C call in the parent; its result (a read's arrays are filled in place)."""
        with self._lock:
            connection = self._free.pop() if self._free else None
        if connection is None:
            connection = self.connect("calls")
        wire.send(connection, (name, args))
        status, result, arrays, events_before = wire.receive(connection)
        with self._lock:
            self._free.append(connection)
        if name in ("stop_task", "clear_task", "task_control") and args:
            self.discarded[args[0]] = events_before  # a stop discards pending events
        mine = [a for a in args if isinstance(a, np.ndarray)]
        for target, filled in zip(mine, arrays, strict=False):
            np.copyto(target, filled)
        if status == "error":
            kind, message, code, count = result
            where = caller()
            if NOT_MODELLED in message and where:
                message = f"{where}: {message}"
            cls = _ERRORS[kind]
            if cls is nidaqmx.errors.DaqError:
                raise cls(message, code)
            raise cls(message, code, count)
        if name == "read_analog_f64":
            return mine[0], result[1]
        return result

    def listen(self) -> None:
        """Start the thread that calls the callbacks (once)."""
        with self._lock:
            if self._events is not None:
                return
            connection = self.connect("events")
            self._events = threading.Thread(
                target=self._dispatch, args=(connection,), name="DAQmx events", daemon=True
            )
            self._events.start()

    def _dispatch(self, connection: Connection) -> None:
        while True:
            try:
                number, kind, handle, *event = wire.receive(connection)
            except (EOFError, OSError, ValueError):
                return
            registered = self.callbacks.get((kind, handle))
            if registered is None or number <= self.discarded.get(handle, 0):
                continue
            callback, data = registered
            try:
                callback(handle, *event, data)
            except Exception:  # printed, as from a C callback; the events go on
                traceback.print_exc(file=sys.stderr)


_link: _Link | None = None
_link_lock = threading.Lock()


def _current_link() -> _Link:
    global _link
    with _link_lock:
        if _link is None or _link.pid != os.getpid():  # a forked child is a new session
            address, key = os.environ.get(ADDRESS_VARIABLE), os.environ.get(KEY_VARIABLE)
            if not (address and key):
                raise RuntimeError(
                    f"{ADDRESS_VARIABLE} and {KEY_VARIABLE} are not set: run the program with "
                    "`labgyro sim run -- python PROGRAM`"
                )
            _link = _Link(address, bytes.fromhex(key))
        return _link


class RemoteInterpreter(BaseInterpreter):
    """The interpreter nidaqmx uses in ``labgyro sim run``'s child: every C call goes to the
    parent's simulated driver; callbacks stay here."""

    def __init__(self) -> None:
        self._link = _current_link()

    @property
    def driver_version(self) -> DriverVersion:
        """The parent's simulated driver version."""
        return DriverVersion(*self._link.call("driver_version", ()))

    def hash_task_handle(self, task_handle: Any) -> int:
        """A task handle's hash (handles are integers)."""
        return hash(task_handle)

    def register_every_n_samples_event(
        self, task: Any, every_n_samples_event_type: int, n_samples: int, options: int,
        callback_function: Callable[..., Any], callback_data: Any,
    ) -> EventHandler:  # fmt: skip
        """Register in the parent; the callback is called here, on the events thread."""
        arguments = (task, every_n_samples_event_type, n_samples, options)
        return self._register(
            "every_n", task, callback_function, callback_data,
            "register_every_n_samples_event", arguments,
        )  # fmt: skip

    def unregister_every_n_samples_event(self, task: Any, every_n_samples_event_type: int) -> None:
        """Unregister in the parent and here."""
        self._link.call("unregister_every_n_samples_event", (task, every_n_samples_event_type))
        self._link.callbacks.pop(("every_n", task), None)

    def register_done_event(
        self, task: Any, options: int, callback_function: Callable[..., Any], callback_data: Any
    ) -> EventHandler:
        """Register in the parent; the callback is called here, on the events thread."""
        return self._register(
            "done", task, callback_function, callback_data, "register_done_event", (task, options)
        )

    def unregister_done_event(self, task: Any) -> None:
        """Unregister in the parent and here."""
        self._link.call("unregister_done_event", (task,))
        self._link.callbacks.pop(("done", task), None)

    def _register(
        self, kind: str, task: Any, callback: Callable[..., Any], data: Any, name: str, args: tuple
    ) -> EventHandler:
        self._link.listen()
        self._link.callbacks[(kind, task)] = (callback, data)
        try:
            self._link.call(name, (*args, None, None))
        except BaseException:
            self._link.callbacks.pop((kind, task), None)
            raise
        return EventHandler()


def _forwarding(name: str) -> Callable[..., Any]:
    def method(self: RemoteInterpreter, *args: Any) -> Any:
        return self._link.call(name, args)

    method.__name__ = name
    return method


for _name in sorted(RemoteInterpreter.__abstractmethods__):
    if getattr(getattr(RemoteInterpreter, _name), "__isabstractmethod__", False):
        setattr(RemoteInterpreter, _name, _forwarding(_name))
RemoteInterpreter.__abstractmethods__ = frozenset()
