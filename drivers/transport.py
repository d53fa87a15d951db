"""A line-oriented serial transport on pyserial, with one lock per port and a transcript.

:func:`open_port` opens anything :func:`serial.serial_for_url` understands: a real port
(``COM3``, ``/dev/ttyUSB0``), a pseudo-terminal path, ``socket://host:port`` or
``loop://``. :class:`LineTransport` writes a command with its terminator and reads one
reply up to a terminator or prompt. A reply must be complete within
``LineSettings.timeout`` seconds of its command's write, else it is given up. Every
exchange is kept, with timestamps from an injectable clock and every byte read, for the
run's event log.

A lost link: when the port fails (a USB adapter unplugged, a dropped socket), the
transport closes it and counts as disconnected. Its next exchange, or an explicit
:meth:`LineTransport.reconnect`, opens the port again with ``reopen`` (the same URL),
runs ``on_reopen`` (the driver's restoration: STO first where the table may be moving,
then its limits) and only then sends the command. ``on_link`` hears of both.

Late replies: a reply to a command that timed out may still come. The transport counts
such unanswered commands and skips that many replies before it takes one as the next
command's, so a late reply is never read as, say, the acknowledgement of a stop. When a
command times out after a skipped reply, the count may have been wrong (the instrument
may have lost a command, or a reply): the transport then waits for the line to be quiet
for ``RESYNC_QUIET_READS`` read timeouts, discarding what comes, and owes nothing.
"""

import abc
import contextlib
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, ClassVar, Protocol, Self

import serial

from drivers.interfaces import (
    CommunicationError,
    InstrumentError,
    InstrumentTimeout,
    LimitError,
    LinkEvent,
    ProtocolError,
    SafeStateError,
    reads,
)
from drivers.visa_port import is_visa_resource, open_visa_port

try:  # POSIX: a pseudo-terminal whose other end has gone raises termios.error (not OSError)
    from termios import error as _TerminalError
except ImportError:  # Windows
    _TerminalError = OSError

#: Consecutive empty reads (each one read timeout long) that make the line quiet again.
RESYNC_QUIET_READS = 5
#: A line that is never quiet for that long within this many reads is a fault.
RESYNC_MAX_READS = 100_000

#: What a failing port raises: pyserial's errors, the OS's, and a dead pseudo-terminal's.
PORT_ERRORS = (serial.SerialException, OSError, _TerminalError)


class SerialPort(Protocol):
    """The part of a pyserial port the transport uses."""

    def write(self, data: bytes, /) -> int | None: ...

    def read(self, size: int = 1, /) -> bytes: ...

    def reset_input_buffer(self) -> None: ...

    def close(self) -> None: ...


@dataclass(frozen=True)
class LineSettings:
    """Framing and timing of a line-oriented serial link.

    Attributes:
        baudrate: bits per second (ignored by ``socket://`` and ``loop://``).
        bytesize: data bits, 5-8.
        parity: ``"N"``, ``"E"``, ``"O"``, ``"M"`` or ``"S"``.
        stopbits: 1, 1.5 or 2.
        write_terminator: bytes appended to every command.
        read_terminators: a reply ends at the first of these (e.g. a ``b">"`` prompt).
        skip_leading: bytes discarded before a reply's first byte (stray line ends).
        timeout: longest wait for a whole reply after its command is written, s (also
            the port's read and write timeout).
        max_reply_bytes: a longer reply without a terminator is a protocol error.
        framing_keys: where these settings come from, e.g. the rig file's keys
            (``"[table] baudrate, terminator, prompt"``), named when a reply does not come.
    """

    baudrate: int = 9600
    bytesize: int = 8
    parity: str = "N"
    stopbits: float = 1
    write_terminator: bytes = b"\r"
    read_terminators: tuple[bytes, ...] = (b"\n",)
    skip_leading: bytes = b"\r\n"
    timeout: float = 2.0
    max_reply_bytes: int = 4096
    framing_keys: str = ""

    def __post_init__(self) -> None:
        if not self.read_terminators or not all(self.read_terminators):
            raise ValueError(f"read terminators {self.read_terminators!r} must be non-empty")
        if not (self.timeout > 0.0):
            raise ValueError(f"timeout {self.timeout!r} s must be > 0")


@dataclass(frozen=True)
class Exchange:
    """One command and its reply, for the event log.

    Attributes:
        instrument: the transport's instrument name.
        sent_at: clock time the command was written, s.
        sent: the bytes written, terminator included.
        replied_at: clock time the reply ended (or failed), s; None for a write without reply.
        reply: the reply bytes without terminator; None for a write without reply.
        error: the error's message when the exchange failed, else None.
        received: every byte read for this exchange, as it came: late replies skipped,
            leading line ends and the terminator or prompt included; None for a write.
    """

    instrument: str
    sent_at: float
    sent: bytes
    replied_at: float | None = None
    reply: bytes | None = None
    error: str | None = None
    received: bytes | None = None


def open_port(url: str, settings: LineSettings) -> SerialPort:
    """Open ``url`` (port name, pty path, ``socket://host:port``, ``loop://``) with ``settings``.

    A VISA resource (``GPIB0::19::INSTR``, ``TCPIP0::host::port::SOCKET``,
    ``ASRL/dev/ttyUSB0::INSTR``) is opened through pyvisa-py (the ``visa`` extra, see
    :mod:`drivers.visa_port`). Raises CommunicationError when the port cannot be opened.
    """
    if is_visa_resource(url):
        return open_visa_port(url, settings)
    try:
        return serial.serial_for_url(
            url,
            baudrate=settings.baudrate,
            bytesize=settings.bytesize,
            parity=settings.parity,
            stopbits=settings.stopbits,
            timeout=settings.timeout,
            write_timeout=settings.timeout,
        )
    except (serial.SerialException, ValueError) as error:
        raise CommunicationError(
            url,
            "open",
            f"the port could not be opened ({error})",
            "check the port name or URL, that the cable is connected and that no other "
            "program holds the port",
        ) from error


class LineTransport:
    """Commands and replies over one serial port, one exchange at a time.

    Hold :attr:`lock` (re-entrant) to make several exchanges one unit, e.g. a setting
    and the status query that checks it; single calls take it themselves.
    """

    def __init__(
        self,
        port: SerialPort,
        settings: LineSettings,
        *,
        instrument: str,
        clock: Callable[[], float] = time.time,
        transcript_length: int = 10_000,
        on_exchange: Callable[[Exchange], None] | None = None,
        reopen: Callable[[], SerialPort] | None = None,
    ) -> None:
        """Wrap an open ``port``.

        ``clock`` stamps the transcript (s); the last ``transcript_length`` exchanges are
        kept, and ``on_exchange`` (e.g. the run's event log) is called with each one.
        ``reopen`` opens the port again after it failed (None: it cannot be reopened).
        """
        self.instrument = instrument
        self.settings = settings
        self.lock = threading.RLock()
        self.transcript: deque[Exchange] = deque(maxlen=transcript_length)
        self._port = port
        self._clock = clock
        self._on_exchange = on_exchange
        self._reopen = reopen
        #: The driver's restoration after a reopen, run before any other exchange.
        self.on_reopen: Callable[[], None] | None = None
        #: Told of every lost and restored link (the rig's STOP latch, the GUI).
        self.on_link: Callable[[LinkEvent], None] | None = None
        #: False from a port failure until the port is open again.
        self.connected = True
        #: Commands that timed out whose replies may still arrive.
        self._unanswered = 0
        #: The bytes read during the current exchange.
        self._received = bytearray()
        self._restoring = False

    def write(self, command: str) -> None:
        """Write ``command`` and its terminator; no reply is read."""
        self._exchange(command, read_reply=False)

    def query(self, command: str) -> bytes:
        """Write ``command`` and return its reply, without terminator or leading line ends.

        Raises InstrumentTimeout, CommunicationError, or ProtocolError for an overlong reply.
        """
        return self._exchange(command, read_reply=True)

    def close(self) -> None:
        """Close the port."""
        with self.lock:
            self._port.close()

    def probe(self, data: bytes, *, quiet: float = 0.15, limit: float | None = None) -> bytes:
        """Write ``data`` as given (no terminator added); every byte back until the line is quiet.

        For bring-up (``labgyro rig check``): it reads without knowing the framing, so it
        shows what the instrument really sends. The first byte is awaited for the port's
        timeout; reading then ends after ``quiet`` s without a byte (on a port with a
        settable read ``timeout``, as pyserial's), or ``limit`` s (default the timeout)
        after the write. Recorded as an exchange.
        """
        limit = self.settings.timeout if limit is None else limit
        command = data.decode("latin-1")
        with self.lock:
            if not self.connected:
                self._reconnect(command)
            port: Any = self._port
            read_timeout = getattr(port, "timeout", None)
            self._received.clear()
            sent_at, error = self._clock(), None
            try:
                self._send(command, data)
                deadline = time.monotonic() + limit
                if self._read_byte(command):
                    if read_timeout is not None:
                        port.timeout = quiet
                    while time.monotonic() < deadline and self._read_byte(command):
                        pass
            except InstrumentError as failure:
                error = failure
            finally:
                if read_timeout is not None and port is self._port and self.connected:
                    port.timeout = read_timeout
            received = bytes(self._received)
            reply = None if error else received
            text = None if error is None else str(error)
            self._record(
                Exchange(self.instrument, sent_at, data, self._clock(), reply, text, received)
            )
            if error is not None:
                raise error
            self._unanswered = 0
            return received

    def reconnect(self) -> None:
        """Open the port again and run the driver's restoration (also when still connected).

        CommunicationError when the port cannot be opened (it is still gone) or when the
        transport has no way to reopen it; the restoration's error as it comes.
        """
        with self.lock:
            if self.connected:
                self._lose("reconnect requested")
            self._reconnect("reconnect")

    def _exchange(self, command: str, *, read_reply: bool) -> bytes:
        data = command.encode("ascii") + self.settings.write_terminator
        with self.lock:
            if not self.connected:
                self._reconnect(command)
            self._received.clear()
            sent_at = self._clock()
            try:
                self._send_or_reopen(command, data)
                reply = self._read_reply(command) if read_reply else b""
            except InstrumentError as error:
                received = bytes(self._received) if read_reply else None
                self._record(
                    Exchange(
                        self.instrument, sent_at, data, self._clock(), None, str(error), received
                    )
                )
                raise
            if read_reply:
                received = bytes(self._received)
                self._record(
                    Exchange(self.instrument, sent_at, data, self._clock(), reply, None, received)
                )
            else:
                self._record(Exchange(self.instrument, sent_at, data))
            return reply

    def _send_or_reopen(self, command: str, data: bytes) -> None:
        """Write ``data``; if the port fails the write (nothing went out), reopen it and retry once.

        A port that vanished while idle (an adapter unplugged) fails on the first write
        after; the command never left, so it is sent again on the reopened port, after
        the driver's restoration (STO first where the table may be moving).
        """
        try:
            self._send(command, data)
        except InstrumentTimeout:
            raise
        except CommunicationError as error:
            if self.connected or self._reopen is None or self._restoring:
                raise
            self._record(Exchange(self.instrument, self._clock(), data, error=str(error)))
            self._reconnect(command)
            self._send(command, data)

    def _reconnect(self, command: str) -> None:
        """Reopen the lost port, then restore the driver's settings; raise if it is still gone."""
        if self._restoring:  # the restoration's own exchange failed: do not recurse
            raise CommunicationError(
                self.instrument,
                command,
                "the link was lost again while its settings were being restored",
                "check the cable and the adapter, then reconnect",
            )
        if self._reopen is None:
            raise CommunicationError(
                self.instrument,
                command,
                "the link is down and this transport cannot reopen its port",
                "open the instrument again on its port",
            )
        try:
            port = self._reopen()
        except CommunicationError as error:
            raise CommunicationError(
                self.instrument,
                command,
                f"the link is down and the port cannot be opened again ({error.problem})",
                "plug the adapter or cable back in; the next command reconnects",
            ) from error
        self._port, self.connected, self._unanswered = port, True, 0
        self._restoring = True
        try:
            if self.on_reopen is not None:
                self.on_reopen()
        finally:
            self._restoring = False
        self._tell(LinkEvent(self.instrument, "reconnected", "port reopened, settings restored"))

    def _lose(self, reason: str) -> None:
        """The port failed: close it and count as disconnected until it is opened again.

        A transport without ``reopen`` keeps its port: the next exchange tries it again.
        """
        if not self.connected or self._reopen is None:
            return
        self.connected = False
        with contextlib.suppress(*PORT_ERRORS):
            self._port.close()
        self._tell(LinkEvent(self.instrument, "lost", reason))

    def _tell(self, event: LinkEvent) -> None:
        if self.on_link is not None:
            self.on_link(event)

    def _send(self, command: str, data: bytes) -> None:
        try:
            if not self._unanswered:
                self._port.reset_input_buffer()  # stray bytes are nobody's reply
            self._port.write(data)
        except serial.SerialTimeoutException as error:
            raise InstrumentTimeout(
                self.instrument,
                command,
                "the port did not accept the command in time",
                "check the cable and the instrument's handshake settings",
            ) from error
        except PORT_ERRORS as error:
            raise self._port_failure(command, "writing to", error) from error

    def _read_reply(self, command: str) -> bytes:
        """This command's reply, after the late replies still owed to earlier commands."""
        deadline = time.monotonic() + self.settings.timeout
        skipped = 0
        while True:
            try:
                reply = self._read_one_reply(command, deadline)
            except InstrumentTimeout as timeout:
                if not skipped:
                    self._unanswered += 1
                    raise
                self._resynchronise(command)
                raise InstrumentTimeout(
                    self.instrument,
                    command,
                    f"{timeout.problem}; the {skipped} reply(ies) skipped as late replies to "
                    "earlier commands may have included this one's, so the line was left to "
                    "fall quiet and is in step again",
                    "repeat the command",
                ) from timeout
            if not self._unanswered:
                return reply
            self._unanswered -= 1
            skipped += 1

    def _resynchronise(self, command: str) -> None:
        """Discard bytes until the line is quiet for RESYNC_QUIET_READS reads; owe nothing."""
        quiet = 0
        for _ in range(RESYNC_MAX_READS):
            byte = self._read_byte(command)
            quiet = 0 if byte else quiet + 1
            if quiet == RESYNC_QUIET_READS:
                self._unanswered = 0
                return
        raise CommunicationError(
            self.instrument,
            command,
            "the instrument keeps sending: the line was never quiet to get replies in step",
            "switch the instrument off and on, check its settings, then reconnect",
        )

    def _read_one_reply(self, command: str, deadline: float) -> bytes:
        settings = self.settings
        reply = bytearray()
        while True:
            byte = self._read_byte(command)
            if not byte or time.monotonic() > deadline:
                raise InstrumentTimeout(
                    self.instrument,
                    command,
                    f"no complete reply within {settings.timeout:g} s (received {bytes(reply)!r})",
                    "check that the instrument is on, the cable connected, and the baud rate, "
                    "framing and terminators in its settings"
                    + (f" ({settings.framing_keys})" if settings.framing_keys else "")
                    + " match the instrument",
                )
            if not reply and byte in settings.skip_leading:
                continue
            reply += byte
            for terminator in settings.read_terminators:
                if reply.endswith(terminator):
                    return bytes(reply[: -len(terminator)])
            if len(reply) > settings.max_reply_bytes:
                raise ProtocolError(
                    self.instrument,
                    command,
                    f"the reply exceeds {settings.max_reply_bytes} bytes without a terminator "
                    f"{settings.read_terminators!r}",
                    "check the read terminators in the instrument's settings"
                    + (f" ({settings.framing_keys})" if settings.framing_keys else ""),
                    bytes(reply),
                )

    def _read_byte(self, command: str) -> bytes:
        try:
            byte = self._port.read(1)
        except PORT_ERRORS as error:
            raise self._port_failure(command, "reading from", error) from error
        self._received += byte
        return byte

    def _port_failure(self, command: str, action: str, error: Exception) -> CommunicationError:
        """The error of a failed port, which is closed: the next exchange reopens it."""
        self._lose(f"{action} the port failed ({error})")
        return CommunicationError(
            self.instrument,
            command,
            f"{action} the port failed ({error})",
            "check the cable and that the port still exists: the next command reopens it",
        )

    def _record(self, exchange: Exchange) -> None:
        self.transcript.append(exchange)
        if self._on_exchange is not None:
            self._on_exchange(exchange)


class SerialInstrument(abc.ABC):
    """Base of the drivers that talk over one LineTransport.

    A subclass names its ``MODEL`` and its frozen ``Settings`` class (which has a
    ``line: LineSettings`` field) and implements ``close`` (safe state, then
    ``transport.close()``); a ``with`` block calls ``close`` on the way out, error or not.
    After a lost link the transport reopens the port (on the next command, or
    :meth:`reconnect`) and runs :meth:`restore_after_reconnect` first: the driver's
    :meth:`restore_safety`, then its :meth:`restore_settings` unless :attr:`inhibit` is
    latched (the rig's STOP: nothing but safety may be sent now); the settings then wait
    (:attr:`settings_pending`) until the owner sends them.
    """

    #: Set by the owner (the rig's STOP latch): an object whose ``latched`` is True while
    #: only reads and energy-removing commands may be sent; None: never.
    inhibit: Any = None
    #: A reconnect's settings were held back by :attr:`inhibit` and are not yet restored.
    settings_pending = False

    MODEL: ClassVar[str]
    Settings: ClassVar[type[Any]]

    def __init__(
        self,
        port: SerialPort,
        settings: Any = None,
        *,
        name: str | None = None,
        clock: Callable[[], float] = time.time,
        on_exchange: Callable[[Exchange], None] | None = None,
        reopen: Callable[[], SerialPort] | None = None,
        on_link: Callable[[LinkEvent], None] | None = None,
    ) -> None:
        """Drive the instrument on an open ``port``; ``clock`` (s) stamps the transcript.

        ``reopen`` opens the port again after a failure; ``on_link`` hears of lost and
        restored links.
        """
        self.settings = settings if settings is not None else self.Settings()
        self.on_link = on_link
        self.transport = LineTransport(
            port,
            self.settings.line,
            instrument=name or self.MODEL,
            clock=clock,
            on_exchange=on_exchange,
            reopen=reopen,
        )
        self.transport.on_reopen = self.restore_after_reconnect
        self.transport.on_link = self._link_changed

    @classmethod
    def open(cls, url: str, settings: Any = None, **kwargs: Any) -> Self:
        """Open ``url`` (port, pty path, ``socket://host:port``, ``loop://``, VISA resource).

        The port is reopened on the same ``url`` after a lost link.
        """
        settings = settings if settings is not None else cls.Settings()
        port = open_port(url, settings.line)
        return cls(
            port,
            settings,
            name=f"{cls.MODEL} ({url})",
            reopen=lambda: open_port(url, settings.line),
            **kwargs,
        )

    def reconnect(self) -> None:
        """Reopen the port and restore the settings (:meth:`restore_after_reconnect`)."""
        self.transport.reconnect()

    def restore_after_reconnect(self) -> None:
        """What the transport runs first on a reopened port: safety, then the settings.

        The settings are held back while :attr:`inhibit` is latched (see the class docstring).
        """
        self.restore_safety()
        if self.inhibit is not None and self.inhibit.latched:
            self.settings_pending = True
            return
        self.restore_settings()
        self.settings_pending = False

    @abc.abstractmethod
    def restore_safety(self) -> None:
        """On a reopened port, first: what makes the instrument safe (reads and removals only)."""

    @abc.abstractmethod
    def restore_settings(self) -> None:
        """On a reopened port, after :meth:`restore_safety`: the settings the driver last sent."""

    @reads
    def may_be_moving(self) -> bool:
        """Whether the instrument may still be moving (a table not yet stopped); False here."""
        return False

    def _link_changed(self, event: LinkEvent) -> None:
        if event.state == "lost":
            event = replace(event, may_be_moving=self.may_be_moving())
        if self.on_link is not None:
            self.on_link(event)

    @reads
    def refusal(self, command: str, what: str, allowed: str) -> LimitError:
        """The LimitError that refuses ``command`` before it is sent: ``what is not allowed``."""
        return LimitError(
            self.transport.instrument,
            command,
            f"refused before sending: {what} is not {allowed}",
            f"choose a value in range, or change the range in the {self.MODEL} settings to "
            "the instrument's specification",
        )

    @reads
    def refuse_out_of_range(
        self,
        command: str,
        what: str,
        value: float,
        low: float,
        high: float,
        unit: str,
        at: str = "",
    ) -> None:
        """:meth:`refusal` of ``command`` unless ``low <= value <= high`` (``unit``).

        ``what`` names the value (``amplitude``); ``at`` says what the range depends on
        (``at load INF``).
        """
        if not low <= value <= high:
            allowed = f"in [{low:g}, {high:g}] {unit}" + (f" {at}" if at else "")
            raise self.refusal(command, f"{what} {value!r} {unit}", allowed)

    def every_setting_or_unsafe(
        self,
        settings: tuple[tuple[str, Callable[[], object]], ...],
        failed: str,
        consequence: str,
        remedy: str,
    ) -> None:
        """Apply every ``(name, setting)`` under the transport's lock, each even when one
        before failed; then a SafeStateError: ``failed (each failure); consequence``.

        A lost or garbled reply does not mean a setting did not act, and the last one
        (the minimum output, say) may matter most.
        """
        failures: list[tuple[str, InstrumentError]] = []
        with self.transport.lock:
            for name, setting in settings:
                try:
                    setting()
                except InstrumentError as error:
                    failures.append((name, error))
        if failures:
            error = failures[0][1]
            problems = "; ".join(f"{name}: {failure.problem}" for name, failure in failures)
            raise SafeStateError(
                self.transport.instrument, error.command, f"{failed} ({problems}); {consequence}",
                remedy,
            ) from error

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    @abc.abstractmethod
    def close(self) -> None:
        """Reach the safe state, then close the port."""


def format_fixed(value: float, decimals: int) -> str:
    """``value`` in fixed-point notation with at most ``decimals`` decimals, no trailing zeros.

    ``format_fixed(360.0, 4) == "360"``, ``format_fixed(-12.5, 4) == "-12.5"``; never an
    exponent, never ``-0``.
    """
    text = f"{value:.{decimals}f}"
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text
