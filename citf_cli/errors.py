"""The one exception type the CLI turns into a one-line message and exit code 2, and the
errors of files and their contents that it reports the same way (with
:func:`citf_core.errors.one_line`)."""

import zipfile

# Raised by the file system or by readers of a file the user named (a missing, unreadable
# or misplaced path, a truncated archive or shard, XML or text that does not parse, a
# number too large for the format): what the user can fix, wherever it is raised.
FILE_ERRORS: tuple[type[BaseException], ...] = (
    OSError,
    EOFError,
    SyntaxError,  # xml.etree's ParseError and lxml's XMLSyntaxError derive from it
    UnicodeDecodeError,
    zipfile.BadZipFile,
    OverflowError,
)


class CliError(Exception):
    """A problem with the user's input or invocation, reported without a traceback."""
