"""The rig's one path to each instrument: STOP's latch, the rig's limits, the ledger, the log.

:class:`CommandPath` stands in front of every instrument of a rig. Each call of a method
goes through it, and what it lets through depends on what the driver declares next to
the method (:func:`drivers.interfaces.reads`, :func:`~drivers.interfaces.removes_energy`):

- a *read* is passed on and its value entered in the ledger (:mod:`labgyro.ledger`);
- an *energy-removing* command is always passed on, and entered as a command;
- every other method, declared or not, new or a plug-in's, may move or energise
  something: it passes the instrument's gate of STOP's latch (:class:`MotionInhibit`,
  refused before a byte while latched) and the rig's limits (any parameter the role
  bounds by name, :class:`~labgyro.instruments.base.Limited`), then it is entered and sent.

Instruments without a wire (the shaker, the DAQ, a plug-in's) also have their calls
logged to the rig's event log; serial instruments log their bytes themselves.
:func:`unwrapped` finds the driver inside.
"""

import functools
import inspect
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from drivers.interfaces import DAQ, Effect, InterlockError, LimitError, effect_of
from labgyro.instruments.base import Role, limit_problems

if TYPE_CHECKING:
    from labgyro.rig import Rig

#: The DAQ's data method: its samples go to the run file, not to the event log.
_DATA_METHOD = DAQ.read_block.__name__


class MotionInhibit:
    """STOP's latch: once set, every command that is not a read or energy-removing is refused.

    Each instrument has a gate: a gated command holds it from its check to its last
    byte, and the safe state takes it before commanding the instrument, so a command that
    passed its check before STOP ends before the STO, and none starts after.
    """

    def __init__(self, instruments: tuple[str, ...]) -> None:
        self._latched = threading.Event()
        self.reason = ""
        self.gates = {name: threading.RLock() for name in instruments}

    @property
    def latched(self) -> bool:
        """Whether STOP is latched."""
        return self._latched.is_set()

    def latch(self, reason: str) -> None:
        """Set the inhibit (before the first STO byte)."""
        self.reason = reason
        self._latched.set()

    def release(self) -> None:
        """Clear it: only an operator's explicit action (Release STOP, a new run) does this."""
        self._latched.clear()
        self.reason = ""

    def refusal(self, instrument: str, command: str) -> InterlockError:
        """The error that refuses ``command`` of ``instrument`` while latched."""
        return InterlockError(
            instrument,
            command,
            f"refused: STOP is latched ({self.reason}); nothing was sent",
            "make the rig safe to move, then release STOP (the GUI's Release STOP button); "
            "each labgyro run from the command line starts on a new rig, with STOP released",
        )

    def permit(self, instrument: str, command: str) -> threading.RLock:
        """The instrument's gate, taken; InterlockError (gate free again) while latched."""
        gate = self.gates[instrument]
        gate.acquire()
        if self.latched:
            gate.release()
            raise self.refusal(instrument, command)
        return gate


class CommandPath:
    """``target``, the instrument of ``section`` of ``rig``, as the rig's callers see it.

    Attributes that are not callables (settings, a DAQ's channels) are passed through as
    they are; every call goes through :meth:`_call` (see the module docstring).
    """

    def __init__(self, target: Any, section: str, role: Role, rig: "Rig") -> None:
        self._target, self._section, self._role, self._rig = target, section, role, rig
        self._log_calls = not rig.config.kind(section).serial
        self._name = getattr(target, "name", section)

    @property
    def inner(self) -> Any:
        """The instrument behind the path."""
        return self._target

    def __getattr__(self, attribute: str) -> Any:
        value = getattr(self._target, attribute)
        if not callable(value) or isinstance(value, type):
            return value

        @functools.wraps(value)
        def through_the_rig(*args: Any, **kwargs: Any) -> Any:
            return self._call(attribute, value, args, kwargs)

        return through_the_rig

    def _call(
        self, method: str, function: Callable[..., Any], args: tuple, kwargs: dict
    ) -> Any:
        effect = effect_of(self._target, method)
        ledger = self._rig.ledger
        if effect is Effect.READ:
            result = self._logged(method, function, args, kwargs, method != _DATA_METHOD)
            ledger.read(self._section, method, result)
            return result
        arguments = _arguments(function, args, kwargs)
        command = ledger.commanded(self._section, method, arguments)
        if effect is Effect.REMOVES_ENERGY:
            return self._send(command, method, function, args, kwargs)
        try:
            gate = self._permit(method)
        except InterlockError as refused:
            ledger.settle(command, f"refused: {refused.problem}")
            raise
        try:
            problems = limit_problems(self._role, arguments, self._rig.limits)
            if problems:
                refusal = LimitError(
                    self._name,
                    command.text,
                    "refused before sending: " + "; ".join(problems),
                    "choose a value within the rig's limits, or change [limits] in the rig "
                    "file if the rig allows more",
                )
                ledger.settle(command, f"refused: {refusal.problem}")
                raise refusal
            return self._send(command, method, function, args, kwargs)
        finally:
            gate.release()

    def _permit(self, method: str) -> threading.RLock:
        """The gate of STOP's latch, taken; InterlockError while latched, or while this
        thread's commands are refused (a step that declared it commands nothing)."""
        reason = self._rig.refusal_reason()
        if reason is not None:
            raise InterlockError(
                self._name,
                method,
                f"refused: {reason} commands no instrument (its step is not rehearsed by "
                "the dry run); nothing was sent",
                "declare the step rehearsed (the default) if it commands an instrument",
            )
        return self._rig.inhibit.permit(self._section, method)

    def _send(
        self, command: Any, method: str, function: Callable[..., Any], args: tuple, kwargs: dict
    ) -> Any:
        try:
            result = self._logged(method, function, args, kwargs, True)
        except BaseException as error:
            self._rig.ledger.settle(command, f"failed: {error}")
            raise
        self._rig.ledger.settle(command, "done")
        return result

    def _logged(
        self, method: str, function: Callable[..., Any], args: tuple, kwargs: dict, log: bool
    ) -> Any:
        """``function(*args, **kwargs)``; on an instrument without a wire, logged to the rig."""
        if not (log and self._log_calls):
            return function(*args, **kwargs)
        text = _call_text(method, args, kwargs)
        sent = self._rig.clock.now()
        try:
            result = function(*args, **kwargs)
        except Exception as error:
            self._rig.log(self._name, text, reply=None, error=str(error), sent=sent)
            raise
        self._rig.log(self._name, text, reply=None if result is None else str(result), sent=sent)
        return result

    def __repr__(self) -> str:
        return f"<{self._section} through the rig: {self._target!r}>"


def _arguments(function: Callable[..., Any], args: tuple, kwargs: dict) -> dict[str, Any]:
    """The call's arguments by parameter name (defaults filled in), as far as they bind."""
    try:
        bound = inspect.signature(function).bind(*args, **kwargs)
    except (TypeError, ValueError):  # the call itself will say what is wrong
        return {f"arg{i}": value for i, value in enumerate(args)} | kwargs
    bound.apply_defaults()
    return dict(bound.arguments)


def _call_text(method: str, args: tuple, kwargs: dict) -> str:
    parts = [repr(a) for a in args] + [f"{k}={v!r}" for k, v in kwargs.items()]
    return f"{method}({', '.join(parts)})"


def unwrapped(instrument: Any) -> Any:
    """The driver behind ``instrument``, through the rig's and the GUI's wrappers."""
    while hasattr(instrument, "inner"):
        instrument = instrument.inner
    return instrument


def driver_class(instrument: Any) -> str:
    """``module.Class`` of the driver behind ``instrument`` (through the rig's wrappers)."""
    kind = type(unwrapped(instrument))
    if kind.__name__.startswith("Rig") and kind.__bases__:  # the rig's own subclass
        kind = kind.__bases__[0]
    return f"{kind.__module__}.{kind.__qualname__}"
