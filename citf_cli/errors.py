"""The one exception type the CLI turns into a one-line message and exit code 2."""


class CliError(Exception):
    """A problem with the user's input or invocation, reported without a traceback."""


def one_line(exc: BaseException) -> str:
    """The exception's message on one line (its type's name when it has none)."""
    return " ".join(str(exc).split()) or type(exc).__name__
