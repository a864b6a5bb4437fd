"""Bad input: one exception family and one way of reading input files.

Every message names the file, the place in it and the problem, on one line;
the command prints it and exits with status 2.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["InputError", "read_input"]


class InputError(ValueError):
    """Bad input: the message names the file, the place and the problem."""


def read_input(path: str | Path, error: type[InputError] = InputError) -> str:
    """The text of an input file, or ``error`` saying why it cannot be read."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise error(f"{path}: byte {e.start}: not UTF-8 text") from None
    except OSError as e:
        raise error(f"{path}: cannot read ({e.strerror})") from None
