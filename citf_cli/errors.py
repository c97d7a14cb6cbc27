"""The one exception type the CLI turns into a one-line message and exit code 2."""


class CliError(Exception):
    """A problem with the user's input or invocation, reported without a traceback."""
