"""Scenario errors and warnings, and pydantic errors turned into one line.

Every failure to load a scenario is a ``ScenarioError`` whose message is one line:
``<file>: <field path>: <what is wrong>``. Inside loading, a ``FieldError`` carries the
field path and the message until the file label is known.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

from pydantic import ValidationError

from ..currents.config import MODEL_NAMES as CURRENT_MODELS
from ..errors import one_line


class ScenarioError(ValueError):
    """Bad scenario input. ``str()`` is one line: ``<file>: <field path>: <what is wrong>``."""


class ScenarioWarning(UserWarning):
    """Something in a scenario that works but is probably not what was meant."""


class FieldError(ValueError):
    """A bad value at a scenario field path (e.g. ``obstacles[3].file``)."""

    def __init__(self, loc: str, message: str) -> None:
        super().__init__(f"{loc}: {message}")
        self.loc = loc
        self.message = message


_TYPE_NAMES = {
    "float_type": "a number",
    "float_parsing": "a number",
    "int_type": "an integer",
    "int_from_float": "an integer",
    "bool_type": "true or false",
    "string_type": "a string",
    "list_type": "a list",
    "dict_type": "a table",
    "model_type": "a table",
    "model_attributes_type": "a table",
    "tuple_type": "a list",
}


_UNION_MEMBER_NAMES = ("float", "int", "str", "bool", "constrained-float", "constrained-int")


def _loc_path(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
            continue
        # pydantic adds union members (discriminator tags, type names) to the location.
        if part in ("sphere", "box", "cylinder", "capsule", "mesh") and out.endswith("]"):
            continue
        if part in CURRENT_MODELS and out == "current":  # the [current] union's tags
            continue
        if any(ch in part for ch in "[]()") or part in _UNION_MEMBER_NAMES:
            continue
        out += f".{part}" if out else part
    return out


def _short(value: Any) -> str:
    r = repr(value)
    return r if len(r) <= 40 else r[:37] + "..."


def _format_error(err: Mapping[str, Any]) -> str:
    kind = err["type"]
    ctx = err.get("ctx") or {}
    value = err.get("input")
    if kind == "missing":
        return "missing required key"
    if kind == "extra_forbidden":
        return "unknown key"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<"}.get(kind, "<=")
        bound = next(iter(ctx.values()), "?")
        return f"must be {op} {bound}, got {_short(value)}"
    if kind == "finite_number":
        return f"must be a finite number, got {_short(value)}"
    if kind in _TYPE_NAMES:
        return (
            f"wrong type: expected {_TYPE_NAMES[kind]}, got {type(value).__name__} {_short(value)}"
        )
    if kind == "literal_error":
        return f"must be {ctx.get('expected', '?')}, got {_short(value)}"
    if kind in ("too_short", "too_long"):
        n = ctx.get("min_length") if kind == "too_short" else ctx.get("max_length")
        got = ctx.get("actual_length")
        return f"must have {'at least' if kind == 'too_short' else 'at most'} {n} items, got {got}"
    if kind == "string_pattern_mismatch":
        if "ompl" in str(ctx.get("pattern", "")):
            return f"must be 'rrt', 'rrt_star' or 'ompl:<Name>' (e.g. 'ompl:BITstar'), got {_short(value)}"  # noqa: E501
        return f"must be printable characters (no control characters), got {_short(value)}"
    if kind == "string_too_long":
        return f"must be at most {ctx.get('max_length')} characters long"
    if kind == "union_tag_invalid":
        return f"unknown type {_short(ctx.get('tag'))} (expected {ctx.get('expected_tags')})"
    if kind == "union_tag_not_found":
        return "missing key 'type'"
    msg = str(err.get("msg", kind))
    return msg.removeprefix("Value error, ")


def format_validation(exc: ValidationError) -> str:
    errors = exc.errors()
    # A value failing every member of a union reports once per member: the member whose type
    # matched and failed deeper (a bound, an item) says the most.
    err = min(errors, key=lambda e: (e["type"] in _TYPE_NAMES, -len(e["loc"])))
    path = _loc_path(tuple(err["loc"]))
    msg = _format_error(err)
    if ": " in msg and err["type"] == "value_error":
        # Validators name their sub-field first ("overrides.x: ..."): join it onto the path.
        sub, _, rest = msg.partition(": ")
        if re.fullmatch(r"[\w.\[\]]+", sub):
            path, msg = (f"{path}.{sub}" if path else sub), rest
    extra = len({_loc_path(tuple(e["loc"])) for e in errors}) - 1
    more = f" (and {extra} more)" if extra > 0 else ""
    return one_line(f"{path}: {msg}{more}" if path else f"{msg}{more}")
