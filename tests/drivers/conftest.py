"""Fakes for driver tests: a scripted serial port (PyMeasure-style exchange lists), a clock,
and a fake of the small part of ``nidaqmx`` the DAQ drivers use.

A script is a list of ``(expected write, reply)`` pairs. The reply is the bytes the
port then returns, ``None`` for silence (the transport times out), or an exception
that the next read raises. A write that departs from the script fails the test at
once, and the ``scripted`` fixture fails it at teardown if the script was not played
to its end.
"""

import itertools
import socket
import threading
from collections import deque
from collections.abc import Callable, Iterable

import pytest

from drivers.ni_daq import NidaqmxApi

Reply = bytes | BaseException | None


class ScriptedPort:
    """A serial port that accepts exactly the scripted writes and answers as scripted."""

    def __init__(self, script: Iterable[tuple[bytes, Reply]]) -> None:
        self.script = deque(script)
        self.failures: list[str] = []
        self.closed = False
        self._written = b""
        self._pending = bytearray()
        self._read_error: BaseException | None = None

    def write(self, data: bytes) -> int:
        if self.closed:
            self._fail(f"write {data!r} after close")
        self._written += data
        while self._written:
            if not self.script:
                self._fail(f"unexpected write {self._written!r}: the script has ended")
            expected, reply = self.script[0]
            if self._written.startswith(expected):
                self.script.popleft()
                self._written = self._written[len(expected) :]
                if isinstance(reply, BaseException):
                    self._read_error = reply
                elif reply is not None:
                    self._pending += reply
            elif expected.startswith(self._written):
                break
            else:
                self._fail(f"wrote {self._written!r}, the script expects {expected!r}")
        return len(data)

    def read(self, size: int = 1) -> bytes:
        if self._read_error is not None:
            error, self._read_error = self._read_error, None
            raise error
        data = bytes(self._pending[:size])
        del self._pending[:size]
        return data

    def reset_input_buffer(self) -> None:
        self._pending.clear()

    def arrive(self, data: bytes) -> None:
        """Bytes that arrive without being asked for (e.g. a reply after its timeout)."""
        self._pending += data

    def close(self) -> None:
        self.closed = True

    def check_done(self) -> None:
        assert not self.failures, self.failures
        assert not self._written, f"incomplete write {self._written!r}"
        assert not self.script, f"scripted exchanges never happened: {list(self.script)}"

    def _fail(self, message: str) -> None:
        self.failures.append(message)
        raise AssertionError(message)


@pytest.fixture
def scripted() -> Iterable[Callable[[Iterable[tuple[bytes, Reply]]], ScriptedPort]]:
    """Make scripted ports; each must have played its whole script by the end of the test."""
    ports: list[ScriptedPort] = []

    def make(script: Iterable[tuple[bytes, Reply]]) -> ScriptedPort:
        port = ScriptedPort(script)
        ports.append(port)
        return port

    yield make
    for port in ports:
        port.check_done()


@pytest.fixture
def clock() -> Callable[[], float]:
    """A clock that reads 100.0, 101.0, 102.0, ... s, one step per call."""
    ticks = itertools.count(100.0)
    return lambda: float(next(ticks))


class _FakeCollection:
    """``ai_channels``, ``ao_channels`` and ``timing`` of a FakeDaqTask."""

    def __init__(self, task: "FakeDaqTask") -> None:
        self._task = task

    def add_ai_voltage_chan(self, physical_channel: str, **options) -> None:
        self._task.record("add_ai_voltage_chan", physical_channel, options)

    def add_ao_voltage_chan(self, physical_channel: str, **options) -> None:
        self._task.record("add_ao_voltage_chan", physical_channel, options)

    def cfg_samp_clk_timing(self, rate: float, **options) -> None:
        self._task.record("cfg_samp_clk_timing", rate, options)


class _FakeInStream:
    """``in_stream`` of a FakeDaqTask: setting the input buffer is recorded."""

    def __init__(self, task: "FakeDaqTask") -> None:
        self._task = task

    def __setattr__(self, name: str, value) -> None:
        if name == "input_buf_size":
            self._task.record("in_stream.input_buf_size", value, {})
        super().__setattr__(name, value)


class FakeDaqTask:
    """The part of ``nidaqmx.Task`` the drivers use; records calls, raises scripted failures.

    ``failures`` maps a call name (``"add_ai_voltage_chan"``, ``"write"``, ...) to the
    exception that call raises.
    """

    def __init__(self, name: str, failures: dict[str, BaseException]) -> None:
        self.name = name
        self.failures = failures
        self.calls: list[tuple] = []
        self.ai_channels = self.ao_channels = self.timing = _FakeCollection(self)
        self.in_stream = _FakeInStream(self)
        self.written = None
        self.started = self.stopped = self.closed = False

    def record(self, call: str, target, options: dict) -> None:
        if call in self.failures:
            raise self.failures[call]
        self.calls.append((call, target, options))

    def write(self, data, auto_start: bool) -> None:
        self.record("write", None, {"auto_start": auto_start})
        self.written = data

    def start(self) -> None:
        self.started = True

    def stop(self) -> None:
        self.stopped = True

    def close(self) -> None:
        self.closed = True


class FakeNidaqmx:
    """A fake ``nidaqmx``: makes FakeDaqTasks and hands out one given reader."""

    def __init__(self, failures: dict[str, BaseException] | None = None, reader=None) -> None:
        self.tasks: list[FakeDaqTask] = []
        self.failures = failures or {}
        self.reader = reader

    def api(self) -> NidaqmxApi:
        return NidaqmxApi(task=self.task, multi_channel_reader=self.make_reader)

    def task(self, name: str) -> FakeDaqTask:
        self.tasks.append(FakeDaqTask(name, self.failures))
        return self.tasks[-1]

    def make_reader(self, in_stream):
        assert in_stream is self.tasks[-1].in_stream
        return self.reader


@pytest.fixture
def fake_nidaqmx() -> type[FakeNidaqmx]:
    """The FakeNidaqmx class: ``fake_nidaqmx(failures, reader)``."""
    return FakeNidaqmx


@pytest.fixture
def line_server():
    """Start TCP servers that answer each CR-terminated command with the next scripted reply.

    ``line_server(replies)`` returns the server's ``socket://`` URL and the list the
    commands it receives are appended to.
    """
    started: list[tuple[socket.socket, threading.Thread]] = []

    def start(replies: list[bytes]) -> tuple[str, list[bytes]]:
        server = socket.create_server(("127.0.0.1", 0))
        server.settimeout(10)  # a failing client must not leave the server thread waiting
        commands: list[bytes] = []

        def serve() -> None:
            connection, _ = server.accept()
            with connection:
                for reply in replies:
                    received = b""
                    while not received.endswith(b"\r"):
                        chunk = connection.recv(64)
                        if not chunk:  # the client went away
                            return
                        received += chunk
                    commands.append(received)
                    connection.sendall(reply)

        thread = threading.Thread(target=serve)
        thread.start()
        started.append((server, thread))
        host, port = server.getsockname()
        return f"socket://{host}:{port}", commands

    yield start
    for server, thread in started:
        thread.join()
        server.close()
