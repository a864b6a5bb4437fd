"""Bad input: one exception family and one way of reading input files.

Every message names the file, the place in it and the problem, on one line;
the command prints it and exits with status 2.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["InputError", "read_input", "shown", "shown_key"]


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


def shown(value, limit: int = 40) -> str:
    """A bad value as a message shows it: JSON-like, on one line, at most
    ``limit`` characters (``...`` marks a cut)."""
    import json

    try:
        text = json.dumps(value, ensure_ascii=True)
    except (TypeError, ValueError):
        text = repr(value)
    text = text.replace("\n", " ")
    return text if len(text) <= limit else text[: limit - 3] + "..."


def shown_key(key) -> str:
    """A key as a message names it: bare when it is a short identifier,
    else as :func:`shown` gives it."""
    if isinstance(key, str) and key.isidentifier() and key.isascii() and len(key) <= 40:
        return key
    return shown(key)
