"""Errors that the CLI turns into a one-line message and an exit code."""

from __future__ import annotations


class UserInputError(ValueError):
    """Bad input from the user (a file, a field, an option): exit code 2."""
