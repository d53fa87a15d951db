"""The simulated NI-DAQmx driver served to another process: ``labgyro sim run``'s child.

The world, the card and the driver (:class:`~sim_backends.daqmx.interpreter.
SimulatedInterpreter`) live in the parent, next to the served rate table and generator,
so that every program sees one world. :class:`DriverServer` answers the C calls of
nidaqmx-python in the child (:mod:`sim_backends.daqmx.client`) on a loopback TCP port:
``multiprocessing.connection`` with an authentication key (an HMAC challenge both ways
before any message), messages of data only (:mod:`sim_backends.daqmx.wire`: JSON and
array bytes), one connection per concurrent caller of the child. Events
go back on a connection of their own, numbered: every reply carries the number of the
last one, so that the child drops the events a stop made pending, as DAQmx does. The
tasks of a child that ends (all its connections closed) are cleared, as DAQmx clears a
process's tasks when it exits.
"""

import contextlib
import os
import queue
import threading
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, Listener
from typing import Any

import nidaqmx.errors
import numpy as np
from nidaqmx._base_interpreter import BaseEventHandler

from sim_backends.daqmx import wire
from sim_backends.daqmx.client import ADDRESS_VARIABLE, KEY_VARIABLE
from sim_backends.daqmx.interpreter import SimulatedInterpreter

_EVENT_CALLS = ("register_every_n_samples_event", "register_done_event")


@dataclass
class _Session:
    """One child process: its connections, its tasks, its events waiting to be sent."""

    connections: int = 0
    tasks: set[int] = field(default_factory=set)
    events: "queue.Queue[tuple | None]" = field(default_factory=queue.Queue)
    sent: int = 0  # events numbered so far: a reply tells the child which came before it


class DriverServer:
    """Serves ``interpreter`` on 127.0.0.1 (``port`` 0: a free one) until :meth:`stop`."""

    def __init__(self, interpreter: SimulatedInterpreter, port: int = 0) -> None:
        self.interpreter = interpreter
        self.key = os.urandom(32)
        self._listener = Listener(("127.0.0.1", port), authkey=self.key)
        self._sessions: dict[str, _Session] = {}
        self._lock = threading.Lock()
        self._stopping = False
        self._accepting = threading.Thread(target=self._accept, name="daqmx-server", daemon=True)

    @property
    def address(self) -> str:
        """``HOST:PORT`` of the listening socket."""
        host, port = self._listener.address
        return f"{host}:{port}"

    def environment(self) -> dict[str, str]:
        """The environment variables a child needs to reach the driver."""
        return {ADDRESS_VARIABLE: self.address, KEY_VARIABLE: self.key.hex()}

    def start(self) -> "DriverServer":
        """Start accepting connections."""
        self._accepting.start()
        return self

    def stop(self) -> None:
        """Stop accepting and clear every session's tasks."""
        self._stopping = True
        with contextlib.suppress(OSError):
            self._listener.close()
        with self._lock:
            sessions, self._sessions = list(self._sessions.values()), {}
        for session in sessions:
            session.events.put(None)
            self.interpreter.stop_and_clear(sorted(session.tasks))

    def _accept(self) -> None:
        while not self._stopping:
            try:
                connection = self._listener.accept()
            except Exception:  # closed by stop(), or a client that failed the authentication
                if self._stopping:
                    return
                continue
            threading.Thread(
                target=self._serve, args=(connection,), name="daqmx-client", daemon=True
            ).start()

    def _serve(self, connection: Connection) -> None:
        with connection:
            try:
                _, session_id, role = wire.receive(connection)
            except (EOFError, OSError, ValueError):
                return
            with self._lock:
                session = self._sessions.setdefault(session_id, _Session())
                session.connections += 1
            try:
                if role == "events":
                    self._send_events(connection, session)
                else:
                    self._answer_calls(connection, session)
            finally:
                self._leave(session_id, session)

    def _leave(self, session_id: str, session: _Session) -> None:
        with self._lock:
            session.connections -= 1
            gone = session.connections == 0 and self._sessions.get(session_id) is session
            if gone:
                del self._sessions[session_id]
        if gone:
            session.events.put(None)
            self.interpreter.stop_and_clear(sorted(session.tasks))

    def _answer_calls(self, connection: Connection, session: _Session) -> None:
        while True:
            try:
                name, args = wire.receive(connection)
            except (EOFError, OSError, ValueError):
                return
            reply = self._call(session, str(name), list(args))
            wire.send(connection, (*reply, session.sent))

    def _call(self, session: _Session, name: str, args: list) -> tuple:
        arrays = [a for a in args if isinstance(a, np.ndarray)] if name.startswith("read_") else []
        try:
            if name == "driver_version":
                return "ok", tuple(self.interpreter.driver_version), []
            if name in _EVENT_CALLS:
                args = self._with_callback(session, name, args)
            result = getattr(self.interpreter, name)(*args)
        except nidaqmx.errors.DaqError as error:
            count = getattr(
                error, "samps_per_chan_read", getattr(error, "samps_per_chan_written", 0)
            )
            return "error", (type(error).__name__, str(error), error.error_code, count), arrays
        if name == "create_task":
            session.tasks.add(result[0])
        elif name == "clear_task":
            session.tasks.discard(args[0])
        if isinstance(result, BaseEventHandler):
            result = None
        elif name == "read_analog_f64":
            result = (None, result[1])  # the array comes back once, with the others
        return "ok", result, arrays

    @staticmethod
    def _with_callback(session: _Session, name: str, args: list) -> tuple:
        """The registration with a callback that queues the event for the child."""
        kind = "every_n" if name == "register_every_n_samples_event" else "done"

        def queue_event(handle: int, *event: Any) -> int:
            session.sent += 1
            session.events.put((session.sent, kind, handle, *event[:-1]))
            return 0

        return (*args[:-2], queue_event, None)

    @staticmethod
    def _send_events(connection: Connection, session: _Session) -> None:
        while (event := session.events.get()) is not None:
            try:
                wire.send(connection, event)
            except OSError:
                return
