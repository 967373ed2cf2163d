"""Trace events (DESIGN.md §8): one frozen value per scheduler or world action.

Each event is named after the spec action it records (Submit for
SubmitRequest, Commit for CommitMove, ...) and turns into the trace's JSON
object with :meth:`to_json`. Extra fields beyond the required ones carry
the scheduler's explanations (predicted times, what a request waits for).
"""

from __future__ import annotations

from dataclasses import dataclass

from tether.model.world import Point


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
    rank: int
    predicted_start: float
    predicted_finish: float

    def to_json(self) -> dict:
        return {"t": self.t, "action": "Commit", "move": self.move, "request": self.request,
                "module": self.module, "path": [_pt(p) for p in self.path],
                "precedence": self.precedence, "rank": self.rank,
                "predicted_start": self.predicted_start, "predicted_finish": self.predicted_finish}


@dataclass(frozen=True, slots=True)
class Start:
    t: float
    move: str
    module: str

    def to_json(self) -> dict:
        return {"t": self.t, "action": "Start", "move": self.move, "module": self.module}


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


Event = Submit | Reject | Commit | Start | Complete | Notify | Cancel | Leave | Quiesce
