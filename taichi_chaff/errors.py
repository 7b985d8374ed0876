"""Errors that are the user's: the CLI prints them as one line and exits with code 2.

Anything else that escapes a command is a bug in taichi-chaff: the CLI shows its
traceback and asks for a report.
"""


class UserError(Exception):
    """Bad input: a scenario, a file, an option, a resource limit. One line of text."""


class ConfigError(UserError, ValueError):
    """A bad scenario or option: the message is one line naming the key path."""


class RunWarning(UserWarning):
    """A result that is valid but likely not what was meant (work wasted, a rough band):
    the CLI prints it as one ``taichi-chaff: warning:`` line."""
