"""Trace events (docs/design.md §8): one frozen value per scheduler or world action.

Each event is named after the spec action it records (Submit for
SubmitRequest, Commit for CommitMove, ...). One table, :data:`EVENTS`,
says for every trace name its class, the spec action it records and its
fields, and is read both ways: :meth:`to_json` writes an event,
:func:`from_json` reads one back (from ``tether schedule``, the daemon's
journal or another implementation), checking every field and naming the
one that is wrong. A test ties the table's spec actions to the disjuncts
of the spec's ``Next``.

Fields beyond the required ones carry the scheduler's explanations
(predicted times, the rank in a cascade); a trace may leave them out, and
may carry further fields of its own (the daemon adds ``seq``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from tether.model.errors import TetherError
from tether.model.world import Point


class EventError(TetherError, ValueError):
    """A trace event that cannot be read: the message names the field."""


def _pt(p: Point) -> list[float]:
    return [p[0], p[1]]


@dataclass(frozen=True, slots=True)
class Submit:
    t: float
    request: str
    process: str
    module: str
    to: Point
    attributes: tuple[str, ...]

    def to_json(self) -> dict:
        return {"t": self.t, "action": "Submit", "request": self.request, "process": self.process,
                "module": self.module, "to": _pt(self.to), "attributes": list(self.attributes)}


@dataclass(frozen=True, slots=True)
class Reject:
    t: float
    request: str
    reason: str

    def to_json(self) -> dict:
        return {"t": self.t, "action": "Reject", "request": self.request, "reason": self.reason}


@dataclass(frozen=True, slots=True)
class Commit:
    t: float
    move: str
    request: str
    module: str
    path: tuple[Point, ...]
    precedence: int
    rank: int | None = None                  # position in its request's post-order cascade (explanation)
    predicted_start: float | None = None     # explanation: a safe estimate
    predicted_finish: float | None = None

    def to_json(self) -> dict:
        out = {"t": self.t, "action": "Commit", "move": self.move, "request": self.request,
               "module": self.module, "path": [_pt(p) for p in self.path], "precedence": self.precedence}
        for key in ("rank", "predicted_start", "predicted_finish"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        return out


@dataclass(frozen=True, slots=True)
class Start:
    t: float
    move: str
    module: str | None = None

    def to_json(self) -> dict:
        out = {"t": self.t, "action": "Start", "move": self.move}
        if self.module is not None:
            out["module"] = self.module
        return out


@dataclass(frozen=True, slots=True)
class Complete:
    t: float
    move: str
    module: str
    at: Point
    owner: str | None

    def to_json(self) -> dict:
        return {"t": self.t, "action": "Complete", "move": self.move, "module": self.module,
                "at": _pt(self.at), "owner": self.owner}


@dataclass(frozen=True, slots=True)
class Notify:
    t: float
    request: str
    process: str

    def to_json(self) -> dict:
        return {"t": self.t, "action": "Notify", "request": self.request, "process": self.process}


@dataclass(frozen=True, slots=True)
class Cancel:
    """A request withdrawn before it was committed: by its process, or
    because the process left (spec: CancelRequest, LeaveProcess)."""

    t: float
    request: str
    process: str

    def to_json(self) -> dict:
        return {"t": self.t, "action": "Cancel", "request": self.request, "process": self.process}


@dataclass(frozen=True, slots=True)
class Leave:
    """A process left (its session ended or its lease expired; spec: LeaveProcess)."""

    t: float
    process: str

    def to_json(self) -> dict:
        return {"t": self.t, "action": "Leave", "process": self.process}


@dataclass(frozen=True, slots=True)
class Quiesce:
    t: float
    waiting: tuple[tuple[str, str], ...]   # (request, what it waits for)

    def to_json(self) -> dict:
        return {"t": self.t, "action": "Quiesce",
                "waiting": [{"request": r, "reason": why} for r, why in self.waiting]}


@dataclass(frozen=True, slots=True)
class Halt:
    """The safety monitor stopped the cell (docs/design.md §7): every module
    stopped where it was (``at``), nothing moves after it. Not an action of
    the spec, whose world has no faults: like Quiesce, a run's last word."""

    t: float
    reason: str
    at: tuple[tuple[str, Point], ...]   # (module, where it came to rest)

    def to_json(self) -> dict:
        return {"t": self.t, "action": "Halt", "reason": self.reason, "at": {m: _pt(p) for m, p in self.at}}


Event = Submit | Reject | Commit | Start | Complete | Notify | Cancel | Leave | Quiesce | Halt


# --- the one table ------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class Kind:
    """A trace name: its class, the spec action it records (None: not an
    action of the spec, a run's last word), and each field's reader."""

    cls: type
    spec: str | None
    readers: tuple[str, ...]   # one per dataclass field, in order


EVENTS: dict[str, Kind] = {
    "Submit": Kind(Submit, "SubmitRequest", ("time", "name", "name", "name", "point", "names")),
    "Reject": Kind(Reject, "RejectRequest", ("time", "name", "text")),
    "Commit": Kind(Commit, "CommitMove", ("time", "name", "name", "name", "path", "int",
                                          "int?", "number?", "number?")),
    "Start": Kind(Start, "StartMove", ("time", "name", "name?")),
    "Complete": Kind(Complete, "CompleteMove", ("time", "name", "name", "point", "owner")),
    "Notify": Kind(Notify, "CompleteMove", ("time", "name", "name")),   # part of the completion (§3.1 notify)
    "Cancel": Kind(Cancel, "CancelRequest", ("time", "name", "name")),
    "Leave": Kind(Leave, "LeaveProcess", ("time", "name")),
    "Quiesce": Kind(Quiesce, None, ("time", "waiting")),
    "Halt": Kind(Halt, None, ("time", "text", "places")),
}
NAMES: dict[type, str] = {k.cls: name for name, k in EVENTS.items()}


def to_json(event: Event) -> dict:
    return event.to_json()


def from_json(obj: object) -> Event:
    """A trace event's JSON object -> its frozen value, or EventError naming
    the field that is missing or wrong. The inverse of ``to_json``."""
    if not isinstance(obj, dict):
        raise EventError(f"an event must be a JSON object, got {_brief(obj)}")
    action = obj.get("action")
    kind = EVENTS.get(action) if isinstance(action, str) else None
    if kind is None:
        raise EventError(f"unknown action {_brief(action)} (expected one of {', '.join(EVENTS)})")
    values = []
    for f, reader in zip(fields(kind.cls), kind.readers):
        optional = reader.endswith("?")
        if f.name not in obj:
            if optional:
                values.append(None)
                continue
            raise EventError(f"required field {f.name!r} is missing")
        values.append(_READERS[reader.rstrip("?")](obj[f.name], f"field {f.name!r}"))
    return kind.cls(*values)


# --- field readers -------------------------------------------------------------------

def _brief(v: object) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _number(v: object, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise EventError(f"{what} must be a finite number, got {_brief(v)}")
    try:
        x = float(v)
    except OverflowError:   # an integer too large for a float
        x = math.inf
    if not math.isfinite(x):
        raise EventError(f"{what} must be a finite number, got {_brief(v)}")
    return x


def _time(v: object, what: str) -> float:
    x = _number(v, what)
    if x < 0:
        raise EventError(f"{what} must not be negative, got {x:g}")
    return x


def _name(v: object, what: str) -> str:
    if not isinstance(v, str) or not v:
        raise EventError(f"{what} must be a non-empty string, got {_brief(v)}")
    return v


def _text(v: object, what: str) -> str:
    if not isinstance(v, str):
        raise EventError(f"{what} must be a string, got {_brief(v)}")
    return v


def _int(v: object, what: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise EventError(f"{what} must be an integer, got {_brief(v)}")
    return v


def _point(v: object, what: str) -> Point:
    if not isinstance(v, list) or len(v) != 2:
        raise EventError(f"{what} must be a pair [x, y], got {_brief(v)}")
    return (_number(v[0], f"{what}[0]"), _number(v[1], f"{what}[1]"))


def _path(v: object, what: str) -> tuple[Point, ...]:
    if not isinstance(v, list) or not v:
        raise EventError(f"{what} must be a non-empty list of points, got {_brief(v)}")
    return tuple(_point(p, f"{what}[{i}]") for i, p in enumerate(v))


def _names(v: object, what: str) -> tuple[str, ...]:
    if not isinstance(v, list) or not all(isinstance(a, str) for a in v):
        raise EventError(f"{what} must be a list of strings, got {_brief(v)}")
    return tuple(v)


def _owner(v: object, what: str) -> str | None:
    if v is not None and not isinstance(v, str):
        raise EventError(f"{what} must be a string or null, got {_brief(v)}")
    return v


def _waiting(v: object, what: str) -> tuple[tuple[str, str], ...]:
    if not isinstance(v, list):
        raise EventError(f"{what} must be a list, got {_brief(v)}")
    out = []
    for i, w in enumerate(v):
        rid = w.get("request") if isinstance(w, dict) else w
        if not isinstance(rid, str):
            raise EventError(f"{what}[{i}] must name a request, got {_brief(w)}")
        reason = w.get("reason", "") if isinstance(w, dict) else ""
        out.append((rid, reason if isinstance(reason, str) else str(reason)))
    return tuple(out)


def _places(v: object, what: str) -> tuple[tuple[str, Point], ...]:
    if not isinstance(v, dict):
        raise EventError(f"{what} must be an object of module -> [x, y], got {_brief(v)}")
    return tuple((_name(m, f"{what} key"), _point(p, f"{what}[{m!r}]")) for m, p in v.items())


_READERS = {"places": _places, "time": _time, "number": _number, "name": _name, "text": _text, "int": _int, "point": _point,
            "path": _path, "names": _names, "owner": _owner, "waiting": _waiting}
