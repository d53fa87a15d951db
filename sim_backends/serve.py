"""Serving byte simulators to real drivers: a pseudo-terminal pair or a localhost TCP port.

A byte simulator (:class:`LineSimulator`: bytes in, reply bytes out) is served by a
:class:`LinkServer` thread: on POSIX a pseudo-terminal pair (:class:`PtyServer`; the
driver opens the slave path, e.g. ``/dev/pts/3``, with ``serial_for_url``) or a TCP port
on 127.0.0.1 only (:class:`TcpServer`; the driver opens ``socket://127.0.0.1:PORT``).
Every simulator call and every advance of the world holds one lock, :attr:`ServedRig.lock`.

:func:`serve_rig` serves the byte simulators of one world (by default the rate table,
1291BR, and the generator, DS345).
With ``speed`` (default 1) a :class:`WorldRunner` thread advances the world with wall
time times ``speed``; with ``speed=None`` the world moves only when the caller advances
it (tests: as fast as possible). Faults are injected out of band through each server's
:attr:`LinkServer.faults` (:mod:`sim_backends.faults`), never by wire commands.
"""

import abc
import contextlib
import os
import re
import select
import socket
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from labgyro.errors import InputError
from labgyro.validation import require_positive
from sim_backends.faults import LinkFaults
from sim_backends.world import Samples, World

#: Longest wait of a server or runner thread before it checks whether it should stop, s.
POLL_INTERVAL = 0.02
#: Bytes read from a link at a time.
READ_SIZE = 4096
#: A decimal number as the instruments take it: sign, fraction, exponent; no inf or nan.
_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")


class WireError(Exception):
    """A command the simulated instrument does not accept (unknown, malformed, refused)."""


def wire_number(text: str, command: str) -> float:
    """``text`` (the argument of ``command``) as a number; WireError unless it is exactly one."""
    text = text.strip()
    if _NUMBER.fullmatch(text) is None:
        raise WireError(f"{command!r}: argument {text!r} is not a number")
    return float(text)


class LineSimulator(abc.ABC):
    """A byte simulator of a line-oriented instrument: complete commands in, reply bytes out.

    :meth:`feed` buffers partial input; each command ends at ``terminator``, or at any one
    of several (stray CR or LF around it are dropped), and is answered by :meth:`respond`.
    ``frame_bytes`` are the bytes of the framing (terminators, prompt), which a garbling
    fault leaves intact. Each of :attr:`listeners` is told of every command answered, as
    ``(command, reply)``: the command's bytes as they came, terminator included, and the
    reply's bytes (before any fault of the link acts on them).
    """

    #: Byte values that frame a reply (kept by the garbling fault).
    frame_bytes: bytes = b"\r\n"

    def __init__(self, terminator: bytes | Sequence[bytes]) -> None:
        ends = [terminator] if isinstance(terminator, bytes) else list(terminator)
        if not ends or not all(ends):
            raise InputError(f"command terminators {ends!r} must be at least one, none empty")
        longest_first = sorted(ends, key=len, reverse=True)
        self._ends = re.compile(b"|".join(re.escape(end) for end in longest_first))
        self._pending = b""
        self.listeners: list[Callable[[bytes, bytes], None]] = []

    def feed(self, data: bytes) -> bytes:
        """Take ``data`` off the wire; the reply bytes to every command it completes."""
        self._pending += data
        replies = []
        while (end := self._ends.search(self._pending)) is not None:
            raw, self._pending = self._pending[: end.end()], self._pending[end.end() :]
            reply = self.respond(raw[: end.start()].strip(b"\r\n"))
            for listener in self.listeners:
                listener(raw, reply)
            replies.append(reply)
        return b"".join(replies)

    @abc.abstractmethod
    def respond(self, command: bytes) -> bytes:
        """The instrument's reply bytes, framing included, to one command (terminator removed)."""


class LinkServer(abc.ABC):
    """A background thread serving one simulator on one link; :meth:`stop` ends it.

    Incoming bytes go to ``simulator.feed`` under ``lock``; the replies pass through
    :attr:`faults` (drop, delay, stall, garble) on their way out.
    """

    def __init__(self, name: str, simulator: LineSimulator, lock: threading.RLock) -> None:
        self.name = name
        self.simulator = simulator
        self.lock = lock
        self.faults = LinkFaults(simulator.frame_bytes, on_drop=self._drop, on_restore=self._open)
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._serve, name=f"sim-{name}", daemon=True)

    @property
    @abc.abstractmethod
    def address(self) -> str:
        """What a driver opens: a pseudo-terminal path or ``socket://127.0.0.1:PORT``."""

    def start(self) -> None:
        """Open the link and start serving."""
        self._open()
        self._thread.start()

    def stop(self) -> None:
        """Stop serving and close the link (waits for the thread)."""
        self._stopping.set()
        if self._thread.is_alive():
            self._thread.join()
        self._drop()

    def _answer(self, data: bytes) -> bytes:
        with self.lock:
            reply = self.simulator.feed(data)
        return self.faults.outgoing(reply, self._stopping)

    def _serve(self) -> None:
        while not self._stopping.is_set():
            self._serve_once()

    @abc.abstractmethod
    def _serve_once(self) -> None:
        """Wait at most POLL_INTERVAL for input and answer it."""

    @abc.abstractmethod
    def _open(self) -> None:
        """Open (or reopen, after a dropped link) the link."""

    @abc.abstractmethod
    def _drop(self) -> None:
        """Close the link (a driver on it sees a broken port)."""


class PtyServer(LinkServer):
    """A simulator on a pseudo-terminal pair (POSIX): the driver opens :attr:`address`.

    The server keeps the slave open too (so the master never reads EIO between clients)
    and raw (no echo, no CR/LF translation). A dropped link closes both ends; restoring
    it opens a new pair, so the slave's path changes. With ``link_path`` the address is
    a symbolic link to the slave that follows it, as a USB adapter's stable device path
    (``/dev/serial/by-id/...``) goes while it is unplugged and comes back.
    """

    _master: int | None = None
    _slave: int | None = None
    _path = ""

    def __init__(
        self,
        name: str,
        simulator: LineSimulator,
        lock: threading.RLock,
        link_path: Path | None = None,
    ) -> None:
        super().__init__(name, simulator, lock)
        self.link_path = link_path

    @property
    def address(self) -> str:
        """The stable link's path, else the slave's, e.g. ``/dev/pts/3``."""
        return str(self.link_path) if self.link_path is not None else self._path

    def _open(self) -> None:
        import tty  # POSIX only: imported where a pseudo-terminal is opened

        master, slave = os.openpty()
        tty.setraw(slave)
        self._master, self._slave, self._path = master, slave, os.ttyname(slave)
        if self.link_path is not None:
            staged = self.link_path.with_name(self.link_path.name + ".new")
            staged.unlink(missing_ok=True)
            staged.symlink_to(self._path)
            staged.replace(self.link_path)

    def _drop(self) -> None:
        # Forget the descriptors before closing them, so the serving thread sees a dropped
        # link (None) rather than a descriptor closed under its select().
        descriptors, self._master, self._slave = (self._master, self._slave), None, None
        if self.link_path is not None:
            self.link_path.unlink(missing_ok=True)
        for fd in descriptors:
            if fd is not None:
                os.close(fd)

    def _serve_once(self) -> None:
        master = self._master
        if master is None:  # dropped: wait for restore
            self._stopping.wait(POLL_INTERVAL)
            return
        try:
            ready, _, _ = select.select([master], [], [], POLL_INTERVAL)
            if not ready:
                return
            reply = self._answer(os.read(master, READ_SIZE))
            if reply:
                os.write(master, reply)
        except OSError:  # the link was dropped under us
            if self._master == master:
                raise


class TcpServer(LinkServer):
    """A simulator on a TCP port of 127.0.0.1, one client at a time (``socket://``).

    ``port`` 0 picks a free port. A dropped link closes the client's connection and
    refuses new ones until restored; the address stays the same.
    """

    def __init__(
        self, name: str, simulator: LineSimulator, lock: threading.RLock, port: int = 0
    ) -> None:
        super().__init__(name, simulator, lock)
        self._listener = socket.create_server(("127.0.0.1", port))
        self._listener.settimeout(POLL_INTERVAL)
        self._port = self._listener.getsockname()[1]
        self._client: socket.socket | None = None
        self._accepting = False

    @property
    def address(self) -> str:
        """``socket://127.0.0.1:PORT``."""
        return f"socket://127.0.0.1:{self._port}"

    def stop(self) -> None:
        """Stop serving, close the connection and the listening socket."""
        super().stop()
        self._listener.close()

    def _open(self) -> None:
        self._accepting = True

    def _drop(self) -> None:
        self._accepting = False
        client, self._client = self._client, None
        if client is not None:
            with contextlib.suppress(OSError):
                client.shutdown(socket.SHUT_RDWR)
            client.close()

    def _serve_once(self) -> None:
        if self._client is None:
            self._accept()
            return
        client = self._client
        try:
            ready, _, _ = select.select([client], [], [], POLL_INTERVAL)
            if not ready:
                return
            data = client.recv(READ_SIZE)
            if not data:  # the driver closed the port
                self._client = None
                client.close()
                return
            reply = self._answer(data)
            if reply:
                client.sendall(reply)
        except OSError:  # the link was dropped under us
            if self._client is client:
                raise

    def _accept(self) -> None:
        try:
            client, _ = self._listener.accept()
        except TimeoutError:
            return
        if self._accepting:
            self._client = client
        else:
            client.close()


class WorldRunner:
    """A thread advancing the world so that world time follows wall time times ``speed``.

    The world advances under ``lock`` in steps of at most POLL_INTERVAL of wall time; the
    lock is free while the runner waits, so commands are answered at the current time.
    A world slower than ``speed`` falls behind and runs flat out. ``on_samples`` gets the
    samples of every step, under the lock (a simulated DAQ card's buffer).
    """

    def __init__(
        self,
        world: World,
        lock: threading.RLock,
        speed: float = 1.0,
        on_samples: Callable[[Samples], None] | None = None,
    ) -> None:
        self.world, self.lock, self.on_samples = world, lock, on_samples
        self.speed = require_positive("speed factor", speed)
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._run, name="sim-world", daemon=True)

    def start(self) -> None:
        """Start advancing the world."""
        self._thread.start()

    def stop(self) -> None:
        """Stop advancing (waits for the thread)."""
        self._stopping.set()
        if self._thread.is_alive():
            self._thread.join()

    def _run(self) -> None:
        start, origin = time.monotonic(), self.world.time
        while not self._stopping.wait(POLL_INTERVAL):
            target = origin + (time.monotonic() - start) * self.speed
            with self.lock:
                samples = self.world.run_until(max(target, self.world.time))
                if self.on_samples is not None:
                    self.on_samples(samples)


@dataclass
class ServedRig:
    """The served instruments of one world: ``links`` by name, one ``lock``, optional runner.

    Names: the roles they play, e.g. ``rate_table`` (1291BR simulator) and ``generator``.
    """

    world: World
    lock: threading.RLock
    links: dict[str, LinkServer]
    runner: WorldRunner | None = None

    @property
    def addresses(self) -> dict[str, str]:
        """Instrument name -> what its driver opens."""
        return {name: link.address for name, link in self.links.items()}

    def advance(self, duration: float) -> Samples:
        """Advance the world by ``duration`` s under the lock (only without a runner)."""
        if self.runner is not None:
            raise InputError("the world of a real-time served rig advances by itself")
        with self.lock:
            return self.world.advance(duration)

    def stop(self) -> None:
        """Stop the runner and every link."""
        if self.runner is not None:
            self.runner.stop()
        for link in self.links.values():
            link.stop()


@contextlib.contextmanager
def serve_rig(
    world: World,
    simulators: dict[str, LineSimulator] | None = None,
    *,
    tcp_port: int | None = None,
    speed: float | None = 1.0,
    link_folder: Path | None = None,
) -> Iterator[ServedRig]:
    """Serve ``simulators`` (byte simulators on ``world``, by name) until the block ends.

    ``simulators`` None: the thesis's rate table and generator, ``rate_table`` (1291BR)
    and ``generator`` (DS345), with the framing and quirks of INSTRUMENTS.md. ``tcp_port``
    None: pseudo-terminals; else TCP on 127.0.0.1, the simulators on ``tcp_port``,
    ``tcp_port + 1``, ... in order (0: free ports). ``speed``: real-time factor of the
    world's runner, or None for no runner. ``link_folder``: pseudo-terminals are served
    behind stable links named as the simulators in that folder (see :class:`PtyServer`).
    """
    if tcp_port is None and not hasattr(os, "openpty"):
        raise InputError("pseudo-terminals need a POSIX system; serve on a TCP port instead")
    if simulators is None:
        # The simulators build on LineSimulator above, so they are imported here.
        from sim_backends.aerosmith_sim import AerosmithSimulator
        from sim_backends.ds345_sim import DS345Simulator

        simulators = {"rate_table": AerosmithSimulator(world), "generator": DS345Simulator(world)}
    lock = threading.RLock()
    links: dict[str, LinkServer] = {}
    rig = ServedRig(world, lock, links)
    try:
        for offset, (name, simulator) in enumerate(simulators.items()):
            if tcp_port is None:
                stable = None if link_folder is None else Path(link_folder) / name
                links[name] = PtyServer(name, simulator, lock, stable)
            else:
                links[name] = TcpServer(name, simulator, lock, tcp_port + offset if tcp_port else 0)
            links[name].start()
        if speed is not None:
            rig.runner = WorldRunner(world, lock, speed)
            rig.runner.start()
        yield rig
    finally:
        rig.stop()
