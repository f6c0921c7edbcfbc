"""Exceptions that carry a user-facing message.

Anything raised as a :class:`PPCInputError` (or a subclass) is bad input from the user: the
``ppc-flight`` command prints its message and exits with code 2, without a traceback.  The message
must name what was wrong (field, value, allowed range or the file) so that it can be fixed.
"""


class PPCInputError(ValueError):
    """Invalid user input: a config value, a command-line option, a data file."""


class ConfigError(PPCInputError):
    """A configuration field has an unknown name, a wrong type or an out-of-range value."""
