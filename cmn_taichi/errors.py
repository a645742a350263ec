"""The one exception type the CLI turns into a single error line and a non-zero exit."""


class CmnError(Exception):
    """A user-facing error: bad input, a missing file, a wrong option.

    The message is printed as one line, without a traceback.
    """
