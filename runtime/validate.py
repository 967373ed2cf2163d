"""`tether validate SCENARIO TRACE`: read a trace and replay it through the model.

The replay itself, the rules and the verdict are the model's
(:mod:`tether.model.replay`); this module reads the trace text (JSON lines,
or one JSON array, keeping each event's line so reports can point at it)
and writes the verdict.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import TextIO

from tether.model.errors import TetherError
from tether.model.replay import validate
from tether.model.world import Scenario


class TraceError(TetherError, ValueError):
    """The trace text cannot be read as trace events at all (exit status 2)."""


# --- reading the trace -------------------------------------------------------

def parse_trace(text: str) -> list[tuple[int, object]]:
    """Trace text -> [(line number, event value)]: JSON lines or one JSON array."""
    body = text.lstrip()
    if body.startswith("["):
        return _parse_array(text)
    out = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            out.append((number, json.loads(line)))
        except json.JSONDecodeError as exc:
            raise TraceError(f"trace line {number}: not valid JSON: {exc.msg} (column {exc.colno})") from None
    return out


def _parse_array(text: str) -> list[tuple[int, object]]:
    """One JSON array, keeping each element's line so reports can point at it."""
    try:
        json.loads(text)
    except json.JSONDecodeError as exc:
        raise TraceError(f"trace line {exc.lineno}: not valid JSON: {exc.msg} (column {exc.colno})") from None
    decoder = json.JSONDecoder()
    pos = text.index("[") + 1
    out = []
    while True:
        pos = _skip(text, pos)
        if text[pos] == "]":
            break
        if text[pos] == ",":
            pos = _skip(text, pos + 1)
        value, end = decoder.raw_decode(text, pos)
        out.append((text.count("\n", 0, pos) + 1, value))
        pos = end
    if _skip(text, pos + 1) < len(text):
        raise TraceError("trace: expected one JSON array of events, found more after it")
    return out


def _skip(text: str, pos: int) -> int:
    while pos < len(text) and text[pos] in " \t\r\n":
        pos += 1
    return pos


def validate_answer(scenario: Scenario, events: Sequence[tuple[int, object]], out: TextIO,
                    complete: bool = False) -> int:
    """The CLI verb's core: the verdict on ``out``; 0 valid (a whole trace,
    or a valid prefix unless ``complete``), 1 invalid."""
    verdict = validate(scenario, events, complete)
    out.write(f"{verdict}\n")
    return 0 if verdict.valid else 1
