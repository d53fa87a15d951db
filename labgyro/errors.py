"""Errors of the labgyro core that a user can act on.

``InputError`` is raised for a value outside what the model or a command accepts; its
message names the value and the limit. Commands turn it into one line on stderr and
exit status 2. ``NumericalError`` reports a computation that could not be trusted
(for example two independent routes to the same quantity disagreeing).
"""


class InputError(ValueError):
    """A user-supplied value is invalid; the message names the value and the limit."""


class NumericalError(RuntimeError):
    """A numerical result failed its own consistency check."""
