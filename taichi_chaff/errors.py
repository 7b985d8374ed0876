"""Errors that are the user's: the CLI prints them as one line and exits with code 2.

Anything else that escapes a command is a bug in taichi-chaff: the CLI shows its
traceback and asks for a report.
"""

import math
import numbers


class UserError(Exception):
    """Bad input: a scenario, a file, an option, a resource limit. One line of text."""


class ConfigError(UserError, ValueError):
    """A bad scenario or option: the message is one line naming the key path."""


class RunWarning(UserWarning):
    """A result that is valid but likely not what was meant (work wasted, a rough band):
    the CLI prints it as one ``taichi-chaff: warning:`` line."""


def check_counts(least: int, **values) -> None:
    """A ``ConfigError`` for the first of ``values`` (a function's keyword arguments) that
    is given (not None) and is not an integer >= ``least``; the message names the argument."""
    for name, value in values.items():
        if value is not None and (isinstance(value, bool) or not isinstance(value, numbers.Integral)
                                  or value < least):
            raise ConfigError(f"{name} = {value!r}: must be an integer >= {least}")


def check_positive(**values) -> None:
    """A ``ConfigError`` for the first of ``values`` that is not a finite number > 0."""
    for name, value in values.items():
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not 0 < value < math.inf:
            raise ConfigError(f"{name} = {value!r}: must be a finite number > 0")
