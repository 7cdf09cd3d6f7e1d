"""The viewer's one error type (its own module, so app and replay need not import each other)."""

from __future__ import annotations

from ..errors import UserInputError


class ViewerError(UserInputError):
    """The viewer cannot start (busy port, bad run directory); one-line message."""
