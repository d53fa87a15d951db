"""A SCPI instrument's message exchange, error queue, status registers and common commands.

:class:`ScpiInstrument` is the part of a byte simulator that IEEE 488.2 and SCPI 1999 fix
for every instrument; a subclass adds its own command table (:meth:`add_commands`) and
``*RST``, ``*TRG``, ``*SAV``, ``*RCL``. What it answers [SCPI]: ``*IDN?``, ``*OPC``,
``*OPC?``, ``*WAI``, ``*CLS``, ``*STB?``, ``*ESR?``, ``*ESE``, ``*SRE``, ``*PSC``, ``*TST?``,
``*OPT?``, ``SYSTem:ERRor[:NEXT]?``, ``SYSTem:VERSion?``. Every error is queued for
``SYST:ERR?`` and sets its bit of the standard event register (command, execution,
device-dependent or query error).
"""

import re
from collections.abc import Callable, Iterable, Sequence

from sim_backends import scpi
from sim_backends.scpi import ScpiError
from sim_backends.serve import LineSimulator

#: Standard event register bits [SCPI]: operation complete, power on.
OPERATION_COMPLETE, POWER_ON = 1 << 0, 1 << 7
#: Status byte bits [SCPI]: error queue not empty, event summary, master summary.
ERROR_QUEUE, EVENT_SUMMARY, MASTER_SUMMARY = 1 << 2, 1 << 5, 1 << 6
#: Header, then its parameters after white space.
_COMMAND = re.compile(r"(\S+)\s*(.*)", re.DOTALL)

Setter = Callable[[str], None]
Query = Callable[[str], str]
#: A command table's row: header pattern text, setting (or None), query (or None).
Row = tuple[str, Setter | None, Query | None]


class ScpiInstrument(LineSimulator):
    """Program messages in, replies out; the error queue and the IEEE 488.2 registers.

    ``errors``: the queue, oldest first (``queue_length`` entries, the last one then
    ``-350,"Queue overflow"``). ``event_status`` starts with power-on set;
    ``event_enable`` (``*ESE``) and ``service_enable`` (``*SRE``) start at 0.
    ``suffixes``: the header suffixes taken (another is -114).
    """

    def __init__(
        self,
        *,
        terminator: bytes,
        reply_terminator: bytes,
        identity: str,
        options: str = "",
        queue_length: int = 20,
        suffixes: Sequence[str] = ("",),
        scpi_version: str = "1999.0",
    ) -> None:
        super().__init__(terminator)
        self.frame_bytes = self._reply_end = reply_terminator
        self.errors: list[tuple[int, str]] = []
        self.event_status, self.event_enable, self.service_enable = POWER_ON, 0, 0
        self.power_on_clear = True
        self._queue_length, self._suffixes = queue_length, tuple(suffixes)
        self._table: list[tuple[scpi.Pattern, Setter | None, Query | None]] = []
        bare, ask = self.bare, self.bare_query
        self.add_commands(
            [
                ("*IDN", None, ask(lambda: identity)),
                ("*OPC", bare(self._operation_complete), ask(lambda: "1")),
                ("*WAI", bare(lambda: None), None),
                ("*CLS", bare(self._clear_status), None),
                ("*STB", None, ask(lambda: f"{self.status_byte():+d}")),
                ("*ESR", None, ask(self._read_event_status)),
                ("*ESE", self._register("event_enable"), self._register_query("event_enable")),
                ("*SRE", self._register("service_enable"), self._register_query("service_enable")),
                ("*PSC", self._set_power_on_clear, ask(lambda: f"{self.power_on_clear:d}")),
                ("*TST", None, ask(lambda: "+0")),
                ("*OPT", None, ask(lambda: options or "0")),
                ("SYSTem:ERRor[:NEXT]", None, ask(self._next_error)),
                ("SYSTem:VERSion", None, ask(lambda: scpi_version)),
            ]
        )

    def add_commands(self, rows: Iterable[Row]) -> None:
        """Add command rows; a header matching two rows runs the first one added."""
        self._table += [(scpi.header_pattern(h), setter, query) for h, setter, query in rows]

    # -- the exchange ---------------------------------------------------------------------

    def respond(self, command: bytes) -> bytes:
        """The replies to the ``;``-separated commands of one program message."""
        try:
            text = command.decode("ascii")
        except UnicodeDecodeError:
            self.push(scpi.SYNTAX_ERROR)
            return b""
        replies: list[str] = []
        path: list[str] = []
        for part in scpi.split_outside_quotes(text, ";"):
            part = part.strip()
            if not part:
                continue
            try:
                path, reply = self._one(part, path)
            except ScpiError as error:
                self.push(error.error)
                continue
            if reply is not None:
                replies.append(reply)
        if not replies:
            return b""
        return ";".join(replies).encode("ascii") + self._reply_end

    def _one(self, text: str, path: list[str]) -> tuple[list[str], str | None]:
        """Carry out one command; the path the next relative header continues, and the reply."""
        header, argument = _COMMAND.fullmatch(text).groups()
        argument = argument.strip()
        query = header.endswith("?")
        header = header.removesuffix("?").upper()
        if header.startswith("*"):
            nodes, next_path = [header], path
        else:
            start = [] if header.startswith(":") else path
            nodes = scpi.header_nodes(header, start, self._suffixes)
            next_path = nodes[:-1]
        for pattern, setter, getter in self._table:
            if scpi.matches(nodes, pattern):
                if query and getter is not None:
                    return next_path, getter(argument)
                if not query and setter is not None:
                    setter(argument)
                    return next_path, None
        raise ScpiError(scpi.UNDEFINED_HEADER)

    def push(self, error: tuple[int, str]) -> None:
        """Queue ``error`` and set its event register bit."""
        self.event_status |= scpi.event_bit(error[0])
        if len(self.errors) < self._queue_length:
            self.errors.append(error)
        else:
            self.errors[-1] = scpi.QUEUE_OVERFLOW

    # -- status ---------------------------------------------------------------------------

    def status_byte(self) -> int:
        """Bit 2 an error queued, 5 an enabled event (``*ESE``), 6 an enabled summary
        (``*SRE``) [SCPI]; 3 questionable, 4 message available, 7 operation never set."""
        byte = ERROR_QUEUE * bool(self.errors)
        byte |= EVENT_SUMMARY * bool(self.event_status & self.event_enable)
        return byte | MASTER_SUMMARY * bool(byte & self.service_enable)

    def _operation_complete(self) -> None:
        self.event_status |= OPERATION_COMPLETE

    def _clear_status(self) -> None:
        """``*CLS``: the error queue and the event register (not the enables) [SCPI]."""
        self.errors.clear()
        self.event_status = 0

    def _read_event_status(self) -> str:
        """``*ESR?``: the standard event register, cleared."""
        status, self.event_status = self.event_status, 0
        return f"{status:+d}"

    def _register(self, name: str) -> Setter:
        return lambda argument: setattr(self, name, scpi.integer(argument, 0, 255))

    def _register_query(self, name: str) -> Query:
        return self.bare_query(lambda: f"{getattr(self, name):+d}")

    def _set_power_on_clear(self, argument: str) -> None:
        self.power_on_clear = scpi.boolean(argument)

    def _next_error(self) -> str:
        """``SYST:ERR?``: the oldest error, removed; ``+0,"No error"`` when none."""
        code, text = self.errors.pop(0) if self.errors else (0, "No error")
        return f'{code:+d},"{text}"'

    # -- helpers --------------------------------------------------------------------------

    @staticmethod
    def bare(action: Callable[[], None]) -> Setter:
        """A command without parameters (one given: -108)."""

        def call(argument: str) -> None:
            if argument:
                raise ScpiError(scpi.PARAMETER_NOT_ALLOWED)
            action()

        return call

    @staticmethod
    def bare_query(read: Callable[[], str]) -> Query:
        """A query without parameters (one given: -108)."""

        def query(argument: str) -> str:
            if argument:
                raise ScpiError(scpi.PARAMETER_NOT_ALLOWED)
            return read()

        return query
