"""Driver of the Ideal Aerosmith 1291BR rate table controller (serial, ASCII mnemonics).

Commands of the thesis (Appendix C.1.1): SRV1, DIR, MXV, VEL, ACL, PPO, RMO, JOG, PVE,
STO; SRV0 and the provisional MOV, HOM, STA, MCO come from independent drivers
(INSTRUMENTS.md). Each command ends with CR; the controller answers with a (possibly
empty) reply and a ``>`` prompt. The wire is in degrees; this driver's interface is SI.

Safety: limits and interlocks are checked before a byte is sent; any error while the
table may be moving sends STO; STO is sent on close and when a ``with`` block ends.
After a lost link the first command on the reopened port is STO if the table may still
be moving, then the MXV and ACL last sent; never SRV1 or a motion. A
failed STO is sent again, up to ``STOP_ATTEMPTS`` in all (after timeouts the transport
needs one exchange to get replies back in step); if none is acknowledged, a
:class:`SafeStateError` says so.
"""

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Concatenate, ParamSpec, TypeVar

from drivers.interfaces import (
    CommandRejected,
    InstrumentError,
    InterlockError,
    LimitError,
    ProtocolError,
    SafeStateError,
    TableStatus,
    reads,
    removes_energy,
)
from drivers.replies import parse_float, parse_int, reply_text
from drivers.transport import LineSettings, SerialInstrument, format_fixed

MODEL = "Aerosmith 1291BR"
#: The commands that can start motion; the driver expects an empty reply to each.
MOVING_COMMANDS = ("SRV1", "JOG", "RMO", "MOV", "HOM")
#: STO commands sent before the table is reported as possibly still moving.
STOP_ATTEMPTS = 3

_P = ParamSpec("_P")
_R = TypeVar("_R")


@dataclass(frozen=True)
class AerosmithSettings:
    """Wire settings and software limits; defaults follow INSTRUMENTS.md.

    Attributes:
        line: 9600 8N1, CR after a command, replies read to the ``>`` prompt [drivers].
        argument_separator: between mnemonic and number: ``""`` gives the thesis form
            ``JOG360``, ``" "`` the drivers' form ``JOG 360``.
        decimals: decimals sent for angles (deg), rates (deg/s), accelerations (deg/s^2).
        error_markers: a reply containing one of these is an error reply [drivers: ``?``].
        interlock_markers: a reply containing one of these reports an interlock (brake,
            servo) [unknown: none by default].
        signed_arguments: False: a negative motion sends DIR0 then the magnitude (thesis);
            True: a signed argument, ``JOG-360`` (one driver).
        positive_direction: the DIR argument for positive rates and angles (thesis: 1 is
            clockwise).
        motion_complete_reply: the MCO reply meaning "complete" [drivers disagree: 1 or 0].
        query_status_word: include the STA word in :meth:`Aerosmith1291BR.status`.
        fault_bits: (bit, description) of the STA word that are faults [unknown: none].
        max_rate: software limit of every rate sent (MXV, VEL, JOG), rad/s (thesis: 500 deg/s).
        max_acceleration: software limit of ACL, rad/s^2 [unknown; 500 deg/s^2 by default].
        standstill_rate: below this rate the table counts as not moving, rad/s.
        rig_section: the rig file's table these settings come from, named by errors.
    """

    line: LineSettings = field(
        default_factory=lambda: LineSettings(
            baudrate=9600, write_terminator=b"\r", read_terminators=(b">",)
        )
    )
    argument_separator: str = ""
    decimals: int = 4
    error_markers: tuple[bytes, ...] = (b"?",)
    interlock_markers: tuple[bytes, ...] = ()
    signed_arguments: bool = False
    positive_direction: int = 1
    motion_complete_reply: int = 1
    query_status_word: bool = False
    fault_bits: tuple[tuple[int, str], ...] = ()
    max_rate: float = math.radians(500.0)
    max_acceleration: float = math.radians(500.0)
    standstill_rate: float = math.radians(0.01)
    rig_section: str = "table"

    def __post_init__(self) -> None:
        if self.positive_direction not in (0, 1):
            raise ValueError(f"positive_direction {self.positive_direction!r} must be 0 or 1")
        for label, value in (
            ("max_rate", self.max_rate),
            ("max_acceleration", self.max_acceleration),
        ):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{label} {value!r} must be finite and > 0 (SI units)")


def _stops_motion_on_error(
    method: Callable[Concatenate["Aerosmith1291BR", _P], _R],
) -> Callable[Concatenate["Aerosmith1291BR", _P], _R]:
    """Run ``method`` holding the port lock; on an InstrumentError while moving, send STO."""

    @functools.wraps(method)
    def guarded(self: "Aerosmith1291BR", *args: _P.args, **kwargs: _P.kwargs) -> _R:
        with self.transport.lock:
            try:
                return method(self, *args, **kwargs)
            except SafeStateError:
                raise
            except InstrumentError as error:
                if self._may_be_moving:
                    self._stop_after(error)
                raise

    return guarded


class Aerosmith1291BR(SerialInstrument):
    """The 1291BR controller behind the RateTable interface (angles rad, rates rad/s).

    Construct it on an open port, or with :meth:`open` on a URL.
    """

    MODEL = MODEL
    Settings = AerosmithSettings
    settings: AerosmithSettings

    #: The servo as this driver last commanded it: off until servo_on (the thesis powers
    #: the controller with the servo switch off).
    _servo_on = False
    #: True from the first byte of a motion command until an STO has been acknowledged.
    _may_be_moving = False
    #: The MXV last sent, rad/s.
    _max_rate_sent: float | None = None
    #: The ACL last sent, rad/s^2.
    _acceleration_sent: float | None = None

    # -- servo and profile -------------------------------------------------------------

    @_stops_motion_on_error
    def servo_on(self) -> None:
        """SRV1: switch the servo (software controller) on."""
        self._command("SRV1")
        self._servo_on = True

    @removes_energy
    @_stops_motion_on_error
    def servo_off(self) -> None:
        """STO, then SRV0 (thesis shutdown order)."""
        self.stop()
        self._command("SRV0")
        self._servo_on = False

    @_stops_motion_on_error
    def set_max_rate(self, rate: float) -> None:
        """MXV: the controller's maximum allowable rate, rad/s, in (0, settings.max_rate]."""
        command = self._spell("MXV", math.degrees(rate))
        self._check_range(command, "maximum rate", rate, self.settings.max_rate, "deg/s")
        self._command(command)
        self._max_rate_sent = rate

    @_stops_motion_on_error
    def set_profile_velocity(self, rate: float) -> None:
        """VEL: velocity of the trapezoidal position profile, rad/s, in (0, maximum rate]."""
        command = self._spell("VEL", math.degrees(rate))
        self._check_range(command, "profile velocity", rate, self._rate_limit(), "deg/s")
        self._command(command)

    @_stops_motion_on_error
    def set_acceleration(self, acceleration: float) -> None:
        """ACL: acceleration of the position profile, rad/s^2, in (0, settings.max_acceleration]."""
        command = self._spell("ACL", math.degrees(acceleration))
        limit = self.settings.max_acceleration
        self._check_range(command, "acceleration", acceleration, limit, "deg/s^2")
        self._command(command)
        self._acceleration_sent = acceleration

    # -- motion --------------------------------------------------------------------------

    @_stops_motion_on_error
    def jog(self, rate: float) -> None:
        """JOG: rotate at a signed constant rate, rad/s, |rate| <= maximum rate."""
        rate_deg_s = math.degrees(rate)
        command = self._spell("JOG", rate_deg_s)
        self._require_servo(command)
        if not (math.isfinite(rate) and abs(rate) <= self._rate_limit()):
            raise self._limit_error(command, "rate", rate_deg_s, self._rate_limit(), "deg/s")
        self._signed_motion("JOG", rate_deg_s)

    @_stops_motion_on_error
    def move_relative(self, angle: float) -> None:
        """RMO: move by a signed angle from the current position, rad."""
        angle_deg = math.degrees(angle)
        command = self._spell("RMO", angle_deg)
        self._require_servo(command)
        self._require_finite(command, "angle", angle_deg, "deg")
        self._signed_motion("RMO", angle_deg)

    @_stops_motion_on_error
    def move_absolute(self, angle: float) -> None:
        """MOV (provisional, [drivers]): move to an absolute position, rad."""
        angle_deg = math.degrees(angle)
        command = self._spell("MOV", angle_deg)
        self._require_servo(command)
        self._require_finite(command, "position", angle_deg, "deg")
        self._may_be_moving = True
        self._command(command)

    @_stops_motion_on_error
    def home(self) -> None:
        """HOM (provisional, [drivers]): home the table."""
        self._require_servo("HOM")
        self._may_be_moving = True
        self._command("HOM")

    @removes_energy
    @_stops_motion_on_error
    def stop(self) -> None:
        """STO: stop any motion; a failed STO is sent again (STOP_ATTEMPTS in all).

        Returns once an STO is acknowledged, even a retry: the table is stopping, which
        is what was asked. The failed attempts are not raised; they stay in the
        transport's transcript and event log (a timeout with its error, an error reply
        with its bytes). SafeStateError when no STO is acknowledged.
        """
        self._may_be_moving = True  # until the controller has taken the STO
        self._send_stop()

    @removes_energy
    def safe_state(self) -> None:
        """The table's safe state: stopped (STO)."""
        self.stop()

    @reads
    def may_be_moving(self) -> bool:
        """Whether a motion was commanded and no STO acknowledged since."""
        return self._may_be_moving

    @removes_energy
    def restore_safety(self) -> None:
        """On a reopened port: STO first if the table may be moving, then a PVE.

        The servo and any motion are left as they are: nothing here switches the servo on
        or starts a motion. The PVE checks that the controller answers.
        """
        if self._may_be_moving:
            self._send_stop()
        self.rate()

    def restore_settings(self) -> None:
        """On a reopened port, after :meth:`restore_safety`: the MXV and ACL last sent."""
        if self._max_rate_sent is not None:
            self._command(self._spell("MXV", math.degrees(self._max_rate_sent)))
        if self._acceleration_sent is not None:
            self._command(self._spell("ACL", math.degrees(self._acceleration_sent)))

    @removes_energy
    def close(self) -> None:
        """STO, then close the port (closed even when STO fails)."""
        try:
            self.stop()
        finally:
            self.transport.close()

    # -- queries -------------------------------------------------------------------------

    @reads
    @_stops_motion_on_error
    def position(self) -> float:
        """PPO: angular position, rad."""
        return math.radians(self._query_number("PPO", "an angular position in deg"))

    @reads
    @_stops_motion_on_error
    def rate(self) -> float:
        """PVE: angular rate, rad/s."""
        return math.radians(self._query_number("PVE", "an angular rate in deg/s"))

    @reads
    @_stops_motion_on_error
    def status_word(self) -> int:
        """STA (provisional, [drivers]): the controller's status word."""
        return parse_status_word(self._command("STA"), self.transport.instrument)

    @reads
    @_stops_motion_on_error
    def motion_complete(self, tolerance: float) -> bool:
        """MCO (provisional, [drivers] disagree): the move ended within ``tolerance`` rad."""
        command = self._spell("MCO", math.degrees(tolerance))
        self._check_range(command, "tolerance", tolerance, math.inf, "deg")
        raw = self._command(command)
        return parse_motion_complete(
            raw, self.transport.instrument, command, self.settings.motion_complete_reply
        )

    @reads
    @_stops_motion_on_error
    def status(self) -> TableStatus:
        """Servo (as commanded by this driver), motion (from PVE), position, rate, faults."""
        position, rate = self.position(), self.rate()
        faults: tuple[str, ...] = ()
        if self.settings.query_status_word:
            word = self.status_word()
            faults = tuple(text for bit, text in self.settings.fault_bits if word >> bit & 1)
        return TableStatus(
            servo_on=self._servo_on,
            moving=abs(rate) > self.settings.standstill_rate,
            position=position,
            rate=rate,
            faults=faults,
        )

    # -- internals -----------------------------------------------------------------------

    def _spell(self, mnemonic: str, value: float) -> str:
        number = format_fixed(value, self.settings.decimals)
        return f"{mnemonic}{self.settings.argument_separator}{number}"

    def _command(self, command: str) -> bytes:
        """Send ``command``, read to the prompt, raise on an error or interlock reply."""
        raw = self.transport.query(command)
        instrument = self.transport.instrument
        if any(marker in raw for marker in self.settings.interlock_markers):
            raise InterlockError(
                instrument,
                command,
                f"the controller reports an interlock (reply {raw!r})",
                "check the emergency brake knob, the physical brake and the servo switch",
            )
        if any(marker in raw for marker in self.settings.error_markers):
            raise CommandRejected(
                instrument,
                command,
                "the controller answered with an error",
                "check the command and its argument against the controller's manual"
                + self._keys_to_check(command),
                raw,
            )
        if command.startswith(MOVING_COMMANDS) and raw.strip():
            section = self.settings.rig_section
            raise ProtocolError(
                instrument,
                command,
                f"the controller answered {raw!r} to a command that moves the table, where "
                "the driver expects an empty reply: an interlock or an error it does not know",
                f"if the reply reports an interlock, add its text to [{section}] "
                f"interlock_markers; if an error, to [{section}] error_markers (both in the "
                "rig file)",
                raw,
            )
        return raw

    def _keys_to_check(self, command: str) -> str:
        """The rig-file keys that would make a rejected ``command`` acceptable, in words."""
        section = self.settings.rig_section
        keys = []
        if any(ch.isdigit() for ch in command):
            keys.append(f"[{section}] argument_separator ({self.settings.argument_separator!r})")
        if "-" in command:
            keys.append(f"[{section}] signed_arguments ({self.settings.signed_arguments})")
        if not keys:
            return ""
        return "; if the controller takes this command in another form, check " + " and ".join(
            keys
        ) + " in the rig file (labgyro rig check tests them)"

    def _query_number(self, command: str, expected: str) -> float:
        return parse_number(self._command(command), self.transport.instrument, command, expected)

    def _send_stop(self, after: InstrumentError | None = None) -> None:
        """Send STO until one is acknowledged, at most STOP_ATTEMPTS times.

        Returns when one was, whether the first or a retry: an acknowledged STO is a
        stop, and the attempts that failed before it are in the transport's transcript
        and event log, not raised. Raises SafeStateError when none was (``after``: the
        error that made this stop necessary, for the message).
        """
        failures: list[InstrumentError] = []
        for _ in range(STOP_ATTEMPTS):
            try:
                self._command("STO")
            except InstrumentError as error:
                failures.append(error)
                continue
            self._may_be_moving = False
            return
        reason = (
            "the stop failed"
            if after is None
            else f"the stop after a failed {after.command!r} failed too"
        )
        raise SafeStateError(
            self.transport.instrument,
            "STO",
            f"{reason}: {STOP_ATTEMPTS} STO sent, none acknowledged "
            f"(last: {failures[-1].problem}); THE TABLE MAY STILL BE MOVING",
            "use the emergency brake knob on the controller now, then check the link",
        ) from failures[-1]

    def _stop_after(self, error: InstrumentError) -> None:
        """Send STO after ``error``; SafeStateError if no STO is acknowledged.

        ``error`` stands either way (the command did fail; the caller raises it), also
        when the STO was acknowledged only on a retry.
        """
        self._send_stop(after=error)

    def _signed_motion(self, mnemonic: str, value: float) -> None:
        """Send a motion command: DIR then the magnitude, or a signed argument."""
        self._may_be_moving = True
        if self.settings.signed_arguments:
            self._command(self._spell(mnemonic, value))
            return
        positive = self.settings.positive_direction
        direction = positive if value >= 0.0 else 1 - positive
        self._command(f"DIR{self.settings.argument_separator}{direction}")
        self._command(self._spell(mnemonic, abs(value)))

    def _rate_limit(self) -> float:
        """The lowest of the software limit and the MXV last sent, rad/s."""
        if self._max_rate_sent is None:
            return self.settings.max_rate
        return min(self.settings.max_rate, self._max_rate_sent)

    def _require_servo(self, command: str) -> None:
        if not self._servo_on:
            raise InterlockError(
                self.transport.instrument,
                command,
                "refused: the servo is off, so the table cannot move",
                "switch the servo on (servo_on, SRV1) after releasing the brakes",
            )

    def _require_finite(self, command: str, label: str, value: float, unit: str) -> None:
        if not math.isfinite(value):
            raise LimitError(
                self.transport.instrument,
                command,
                f"refused: {label} {value!r} {unit} is not finite",
                "give a finite value",
            )

    def _check_range(self, command: str, label: str, value: float, limit: float, unit: str) -> None:
        """Refuse ``value`` (SI) unless 0 < value <= limit (SI); ``unit`` is the wire unit."""
        if not (math.isfinite(value) and 0.0 < value <= limit):
            raise self._limit_error(command, label, math.degrees(value), limit, unit, positive=True)

    def _limit_error(
        self,
        command: str,
        label: str,
        value_wire: float,
        limit: float,
        unit: str,
        *,
        positive: bool = False,
    ) -> LimitError:
        bound = (
            f"in (0, {math.degrees(limit):g}]" if positive else f"within +-{math.degrees(limit):g}"
        )
        return LimitError(
            self.transport.instrument,
            command,
            f"refused before sending: {label} {value_wire:g} {unit} is not {bound} {unit}",
            "choose a value inside the limit, or change the limit in the rate table "
            "settings (max_rate, max_acceleration) or with set_max_rate, within the "
            "table's rating",
        )


def parse_number(raw: bytes, instrument: str, command: str, expected: str) -> float:
    """The number in a reply to ``command``, which may echo the command first."""
    return parse_float(
        reply_text(raw, instrument, command, echo=command), raw, instrument, command, expected
    )


def parse_status_word(raw: bytes, instrument: str) -> int:
    """The STA reply as a non-negative integer status word."""
    text = reply_text(raw, instrument, "STA", echo="STA")
    return parse_int(text, raw, instrument, "STA", "an integer status word", 0, 2**32 - 1)


def parse_motion_complete(raw: bytes, instrument: str, command: str, complete_reply: int) -> bool:
    """The MCO reply: True for ``complete_reply``, False for the other of 0 and 1."""
    text = reply_text(raw, instrument, command, echo=command)
    return parse_int(text, raw, instrument, command, "0 or 1", 0, 1) == complete_reply
