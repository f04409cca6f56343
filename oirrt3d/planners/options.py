"""Planner and optimiser options written as text, ``KEY=VALUE``: one reading for the command
line (``--option``, ``--optimiser-option``) and the viewer's option fields, so that the same text
means the same run in both; and back, the options that differ from their defaults.
"""

from __future__ import annotations

import ast
import dataclasses
from typing import Any


def parse_option(text: str, what: str = "option") -> tuple[str, object]:
    """``"alpha-init=0.1"`` -> ``("alpha_init", 0.1)``.

    The value is a Python literal where it reads as one (numbers, ``True``, strings in quotes,
    lists) and the bare word otherwise (``k-nearest``); dashes in the key become underscores, as
    on the command line. ``what`` names the flag or field in the error.

    Raises
    ------
    ValueError
        Without ``=`` or without a key.
    """
    key, sep, raw = text.strip().partition("=")
    key, raw = key.strip(), raw.strip()
    if not sep or not key:
        raise ValueError(f"{what}: expected KEY=VALUE, got {text.strip()!r}")
    try:
        value = ast.literal_eval(raw)
    except (ValueError, SyntaxError):
        value = raw
    return key.replace("-", "_"), value


def parse_options(text: str, what: str = "options") -> dict[str, object]:
    """Comma-separated options: ``"alpha_init=0.1, constraints=equality"`` ->
    ``{"alpha_init": 0.1, "constraints": "equality"}`` (see :func:`parse_option`); a comma inside
    brackets or quotes belongs to its value (``weights=[1, 2]``).
    """
    items, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(text):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append(text[start:i])
            start = i + 1
    items.append(text[start:])
    return dict(parse_option(item, what) for item in items if item.strip())


def changed_fields(options: Any) -> dict[str, Any]:
    """The fields of a frozen options dataclass that differ from their plain defaults, by name, in
    field order (a field with a default factory is left to its owner).
    """
    out = {}
    for f in dataclasses.fields(options):
        value = getattr(options, f.name)
        if f.default is not dataclasses.MISSING and value != f.default:
            out[f.name] = value
    return out
