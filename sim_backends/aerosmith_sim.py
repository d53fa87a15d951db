"""Byte simulator of the Ideal Aerosmith 1291BR controller on the world's rate table.

Follows the driver's :class:`~drivers.aerosmith_1291br.AerosmithSettings`, so a changed
setting applies to both: commands end with ``line.write_terminator`` (CR; a CR LF is
taken too), the reply is the (possibly empty) answer, CR LF, then the prompt
(``line.read_terminators[0]``, ``>``); an unknown, malformed or refused command gets the
error reply ``?`` (``error_markers[0]``), CR LF, prompt. Mnemonic and argument may be
joined (``JOG360``, thesis) or spaced (``JOG 360``, drivers). The wire is in degrees:
angles deg, rates deg/s, accelerations deg/s^2; the world's table is SI.

Commands: SRV1/SRV0, DIR1/DIR0 (``positive_direction`` is the positive sense), MXV, VEL,
ACL, JOG, RMO, MOV, HOM, STO, PPO, PVE, STA, MCO. JOG and RMO take a magnitude after DIR;
a signed argument is taken only with ``signed_arguments`` (and multiplies the DIR sense).
PPO is the position wrapped to [0, 360) deg by default (the real display's wrapping is
[unknown]). STA is this simulator's own word: bit 0 servo on, bit 1 moving (the real
bits are [unknown]). MCO n replies ``motion_complete_reply`` when the table is at rest
and, after RMO/MOV/HOM, within n deg of the move's target. HOM moves to 0 deg.
"""

import math
from collections.abc import Callable

import numpy as np

from drivers.aerosmith_1291br import AerosmithSettings
from drivers.transport import format_fixed
from labgyro.errors import InputError
from sim_backends.serve import LineSimulator, WireError, wire_number
from sim_backends.world import World

#: Number of decimals of the PPO, PVE replies.
REPLY_DECIMALS = 4
#: A time after which every position move has ended, s (the move's target is read there).
FAR_FUTURE = 1e9


class AerosmithSimulator(LineSimulator):
    """The 1291BR's serial command set on ``world.table``; :meth:`feed` takes the wire bytes.

    ``wrap_degrees``: PPO replies the position modulo this (deg), or unwrapped if None.
    """

    def __init__(
        self,
        world: World,
        settings: AerosmithSettings | None = None,
        *,
        wrap_degrees: float | None = 360.0,
    ) -> None:
        self.settings = settings = settings or AerosmithSettings()
        super().__init__(settings.line.write_terminator[:1])
        self.world = world
        self.wrap_degrees = wrap_degrees
        self._prompt = settings.line.read_terminators[0]
        self.frame_bytes = b"\r\n" + self._prompt
        self._direction = settings.positive_direction
        self._target: float | None = None  # rad, of the last position move
        self._commands: dict[str, tuple[bool, Callable[[float | None], str]]] = {
            # mnemonic: (takes an argument, action of the argument -> reply text)
            "SRV": (True, self._servo),
            "DIR": (True, self._set_direction),
            "MXV": (True, lambda v: self._table(world.table.set_max_rate, math.radians(v))),
            "VEL": (True, lambda v: self._table(world.table.set_profile_velocity, math.radians(v))),
            "ACL": (True, lambda v: self._table(world.table.set_acceleration, math.radians(v))),
            "JOG": (True, self._jog),
            "RMO": (True, self._move_relative),
            "MOV": (True, lambda v: self._move(world.table.move_absolute, math.radians(v))),
            "HOM": (False, lambda _: self._move(world.table.move_absolute, 0.0)),
            "STO": (False, lambda _: self._table(world.table.stop)),
            "PPO": (False, self._position),
            "PVE": (False, self._rate),
            "STA": (False, self._status_word),
            "MCO": (True, self._motion_complete),
        }

    def respond(self, command: bytes) -> bytes:
        """``answer CR LF >`` for one command, or ``? CR LF >`` when it is not accepted."""
        try:
            answer = self._execute(command)
        except (WireError, InputError):
            answer = self.settings.error_markers[0].decode("ascii")
        return answer.encode("ascii") + b"\r\n" + self._prompt

    def _execute(self, command: bytes) -> str:
        try:
            text = command.decode("ascii").strip().upper()
        except UnicodeDecodeError:
            raise WireError(f"{command!r} is not ASCII") from None
        mnemonic, argument = text[:3], text[3:].strip()
        if mnemonic not in self._commands:
            raise WireError(f"unknown command {text!r}")
        takes_argument, action = self._commands[mnemonic]
        if takes_argument != bool(argument):
            raise WireError(f"{text!r}: wrong number of arguments")
        return action(wire_number(argument, text) if argument else None)

    # -- actions (argument in wire units -> reply text) -----------------------------------

    def _table(self, action: Callable[..., None], *values: float) -> str:
        action(*values)
        return ""

    def _servo(self, value: float) -> str:
        if value not in (0.0, 1.0):
            raise WireError(f"SRV{value:g}: the argument must be 0 or 1")
        return self._table(self.world.table.servo_on if value else self.world.table.servo_off)

    def _set_direction(self, value: float) -> str:
        if value not in (0.0, 1.0):
            raise WireError(f"DIR{value:g}: the argument must be 0 or 1")
        self._direction = int(value)
        return ""

    def _signed(self, value: float, mnemonic: str) -> float:
        """The magnitude from the wire with the DIR sense applied."""
        if value < 0.0 and not self.settings.signed_arguments:
            raise WireError(f"{mnemonic}{value:g}: give DIR and a magnitude")
        return value if self._direction == self.settings.positive_direction else -value

    def _jog(self, value: float) -> str:
        self._target = None
        return self._table(self.world.table.jog, math.radians(self._signed(value, "JOG")))

    def _move_relative(self, value: float) -> str:
        angle = math.radians(self._signed(value, "RMO"))
        return self._move(self.world.table.move_relative, angle)

    def _move(self, action: Callable[[float], None], angle: float) -> str:
        action(angle)
        rest_time = np.array(self.world.time + FAR_FUTURE)
        self._target = float(self.world.table.motion(rest_time)[0])
        return ""

    def _status(self):
        return self.world.table.status()

    def _position(self, _: None) -> str:
        degrees = round(math.degrees(self._status().position), REPLY_DECIMALS)
        if self.wrap_degrees is not None:
            degrees %= self.wrap_degrees
        return format_fixed(degrees, REPLY_DECIMALS)

    def _rate(self, _: None) -> str:
        return format_fixed(math.degrees(self._status().rate), REPLY_DECIMALS)

    def _status_word(self, _: None) -> str:
        status = self._status()
        return str(int(status.servo_on) | int(status.moving) << 1)

    def _motion_complete(self, tolerance: float) -> str:
        if tolerance < 0.0:
            raise WireError(f"MCO{tolerance:g}: the tolerance must be >= 0")
        status = self._status()
        complete = not status.moving and (
            self._target is None or abs(math.degrees(status.position - self._target)) <= tolerance
        )
        reply = self.settings.motion_complete_reply
        return str(reply if complete else 1 - reply)
