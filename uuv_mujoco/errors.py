"""Errors that the CLI turns into a one-line message and an exit code."""

from __future__ import annotations


class UserInputError(ValueError):
    """Bad input from the user (a file, a field, an option): exit code 2."""


def one_line(text: object) -> str:
    """``text`` on one line, with control characters (a NUL, say) shown escaped."""
    flat = " ".join(str(text).split())
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in flat)
