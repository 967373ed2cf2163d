"""Scenario documents (docs/design.md §8) parsed into frozen world values.

One small parser, written once and tested hard, instead of checks scattered
over the code: every reader below takes the JSON value and its *path* in the
document (``modules[2].size[0]``) and either returns a typed value or raises
:class:`~tether.model.errors.ScenarioError` naming that path and the value.
Objects are read with an explicit list of required and optional keys, so an
unknown key (a typo) is an error too.

After the structure, the world itself is checked: every module fits in the
workspace (also along the rest of its path), ids are unique, and no two
shadows overlap at the start. The overlap check is O(n log n) (see
:func:`first_overlap`), so loading stays linear-ish for large cells.

Requests are only checked for shape here. Whether a request is *legal*
(known module, destination inside, sensible attributes) is the scheduler's
decision, answered with a rejection, not a load error.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from typing import TypeVar

from tether.model.errors import ScenarioError
from tether.model.cspace import Obstacle, Stand, Sweep, path_clear
from tether.model.kinematics import Profile
from tether.model.tolerance import LENGTH, same_point
from tether.model.world import Edge, Module, Point, Rect, Request, Scenario, Workspace

T = TypeVar("T")

_TOP_KEYS = ({"workspace", "modules", "profile"}, {"requests", "name", "description"})
_WORKSPACE_KEYS = ({"width", "height"}, {"clearance"})
_MODULE_KEYS = ({"id", "size", "cable", "at"}, {"tool", "path"})
_REQUEST_KEYS = ({"process", "module", "to"}, {"attributes", "id"})


# --- readers: (value, path) -> typed value, or ScenarioError ---------------

def read_object(value: object, path: str, keys: tuple[set[str], set[str]]) -> Mapping[str, object]:
    required, optional = keys
    if not isinstance(value, dict):
        raise ScenarioError(path or "scenario", value, "expected a JSON object")
    if required.issubset(value) and (required | optional).issuperset(value):
        return value
    for key in value:
        if key not in required and key not in optional:
            allowed = ", ".join(sorted(required | optional))
            raise ScenarioError(_join(path, key), value[key], f"unknown field (allowed: {allowed})")
    for key in sorted(required):
        if key not in value:
            raise ScenarioError(_join(path, key), None, "required field is missing")
    return value


# The physical range of lengths (mm): a platen up to 100 m a side, where
# float rounding stays far below the one tolerance (tolerance.py); modules
# of at least a millimetre; clearances and tool offsets of sensible size.
WORKSPACE_SIDE = (1.0, 1e5)
MODULE_SIDE = (1.0, 1e5)
CLEARANCE = (0.0, 1e3)
TOOL_OFFSET = 1e5


def read_number(value: object, path: str, *, positive: bool = False, nonnegative: bool = False,
                within: tuple[float, float] | None = None, unit: str = "mm") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(path, value, "expected a number")
    try:
        number = float(value)
    except OverflowError:   # an integer too large for a float
        raise ScenarioError(path, value, "expected a finite number (too large for a float)") from None
    if not math.isfinite(number):
        raise ScenarioError(path, value, "expected a finite number")
    if positive and number <= 0:
        raise ScenarioError(path, value, "must be positive")
    if nonnegative and number < 0:
        raise ScenarioError(path, value, "must not be negative")
    if within is not None and not within[0] <= number <= within[1]:
        raise ScenarioError(path, value, f"must be between {within[0]:g} and {within[1]:g} {unit}")
    return number


def read_string(value: object, path: str) -> str:
    if not isinstance(value, str) or not value:
        raise ScenarioError(path, value, "expected a non-empty string")
    return value


def read_list(value: object, path: str, item: Callable[[object, str], T], *, min_len: int = 0) -> tuple[T, ...]:
    if not isinstance(value, list):
        raise ScenarioError(path, value, "expected a JSON array")
    if len(value) < min_len:
        raise ScenarioError(path, value, f"expected at least {min_len} item(s)")
    return tuple(item(v, f"{path}[{i}]") for i, v in enumerate(value))


def read_point(value: object, path: str, bound: float = math.inf) -> Point:
    if type(value) is list and len(value) == 2:
        x, y = value
        # Fast path for the common case: floats within the bound (false for NaN).
        if type(x) is float and type(y) is float and -bound <= x <= bound and -bound <= y <= bound:
            return (x, y)
    if not isinstance(value, list) or len(value) != 2:
        raise ScenarioError(path, value, "expected a pair [x, y]")
    span = None if bound == math.inf else (-bound, bound)
    return (read_number(value[0], f"{path}[0]", within=span), read_number(value[1], f"{path}[1]", within=span))


def read_size(value: object, path: str, within: tuple[float, float] = MODULE_SIDE) -> tuple[float, float]:
    if type(value) is list and len(value) == 2:
        w, h = value
        if type(w) is float and type(h) is float and within[0] <= w <= within[1] and within[0] <= h <= within[1]:
            return (w, h)
    if not isinstance(value, list) or len(value) != 2:
        raise ScenarioError(path, value, "expected a pair [width, height]")
    return (read_number(value[0], f"{path}[0]", positive=True, within=within),
            read_number(value[1], f"{path}[1]", positive=True, within=within))


_EDGES = {e.value: e for e in Edge}


def read_edge(value: object, path: str) -> Edge:
    edge = _EDGES.get(value) if isinstance(value, str) else None
    if edge is None:
        names = ", ".join(e.value for e in Edge)
        raise ScenarioError(path, value, f"unknown cable edge (expected one of {names})")
    return edge


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


# --- the document ----------------------------------------------------------

def read_workspace(value: object, path: str = "workspace") -> Workspace:
    obj = read_object(value, path, _WORKSPACE_KEYS)
    return Workspace(
        width=read_number(obj["width"], f"{path}.width", positive=True, within=WORKSPACE_SIDE),
        height=read_number(obj["height"], f"{path}.height", positive=True, within=WORKSPACE_SIDE),
        clearance=read_number(obj.get("clearance", 0), f"{path}.clearance", nonnegative=True,
                              within=CLEARANCE),
    )


def read_module(value: object, path: str, workspace: Workspace) -> Module:
    obj = read_object(value, path, _MODULE_KEYS)
    at = read_point(obj["at"], f"{path}.at")
    trail = None
    if "path" in obj:
        trail = read_list(obj["path"], f"{path}.path", read_point, min_len=2)
        if not same_point(trail[0], at):
            raise ScenarioError(f"{path}.path[0]", list(trail[0]),
                                f"the rest of a path starts at the module's position {list(at)}")
        trail = (at,) + trail[1:]   # exactly there, whatever the digits said
    module = Module(
        id=read_string(obj["id"], f"{path}.id"),
        size=read_size(obj["size"], f"{path}.size"),
        cable=read_edge(obj["cable"], f"{path}.cable"),
        at=at,
        tool=read_point(obj.get("tool", [0, 0]), f"{path}.tool", TOOL_OFFSET),
        path=trail,
    )
    if not module.fits(workspace):
        raise ScenarioError(f"{path}.at", list(at), _outside(module, workspace))
    for i, p in enumerate(trail or ()):
        if not module.fits(workspace, p):
            raise ScenarioError(f"{path}.path[{i}]", list(p), _outside(module, workspace))
    return module


def _outside(module: Module, workspace: Workspace) -> str:
    return (f"module {module.id!r} would not fit inside the {workspace.width:g} x "
            f"{workspace.height:g} workspace (footprint {module.size[0]:g} x {module.size[1]:g}, "
            f"tool offset {list(module.tool)})")


def read_request(value: object, path: str) -> Request:
    obj = read_object(value, path, _REQUEST_KEYS)
    return Request(
        process=read_string(obj["process"], f"{path}.process"),
        module=read_string(obj["module"], f"{path}.module"),
        to=read_point(obj["to"], f"{path}.to"),
        attributes=read_list(obj.get("attributes", []), f"{path}.attributes", read_string),
        id=read_string(obj["id"], f"{path}.id") if "id" in obj else None,
    )


def load_scenario(doc: object) -> Scenario:
    """A parsed JSON document -> a checked :class:`Scenario`."""
    top = read_object(doc, "", _TOP_KEYS)
    workspace = read_workspace(top["workspace"])
    raw_modules = top["modules"]
    if not isinstance(raw_modules, list) or not raw_modules:
        raise ScenarioError("modules", raw_modules, "expected a non-empty JSON array of modules")
    modules = tuple(read_module(m, f"modules[{i}]", workspace) for i, m in enumerate(raw_modules))
    seen: dict[str, int] = {}
    for i, m in enumerate(modules):
        if m.id in seen:
            raise ScenarioError(f"modules[{i}].id", m.id, f"duplicate module id (also modules[{seen[m.id]}])")
        seen[m.id] = i
    clash = first_overlap([(m.id, m.shadow(workspace), m.cable) for m in modules])
    if clash is not None:
        a, b = clash
        raise ScenarioError(f"modules[{seen[b]}].at", list(modules[seen[b]].at),
                            f"shadow of module {b!r} overlaps the shadow of module {a!r} at the start")
    crossing = first_crossing(workspace, modules)
    if crossing is not None:
        a, b = crossing
        raise ScenarioError(f"modules[{seen[a]}].path", [list(p) for p in modules[seen[a]].path],
                            f"the rest of module {a!r}'s path runs through "
                            + (f"module {b!r}" if modules[seen[b]].path is None else f"module {b!r}'s path"))
    profile = Profile.from_pairs(top["profile"], field="profile")
    requests = read_list(top.get("requests", []), "requests", read_request)
    named: dict[str, int] = {}
    for i, r in enumerate(requests):
        if r.id is not None:
            if r.id in named:
                raise ScenarioError(f"requests[{i}].id", r.id, f"duplicate request id (also requests[{named[r.id]}])")
            named[r.id] = i
    return Scenario(workspace=workspace, modules=modules, profile=profile, requests=requests)


def scenario_from_json(text: str | bytes) -> Scenario:
    """JSON text -> :class:`Scenario`; a syntax error is a ScenarioError too."""
    try:
        doc = json.loads(text)
    except RecursionError:
        raise ScenarioError("scenario", _snippet(text), "not valid JSON: nested too deeply") from None
    except ValueError as exc:   # JSONDecodeError, UnicodeDecodeError, an integer of too many digits
        raise ScenarioError("scenario", _snippet(text), f"not valid JSON: {exc}") from None
    return load_scenario(doc)


def _snippet(text: str | bytes) -> str:
    s = text.decode("utf-8", "replace") if isinstance(text, bytes) else text
    return s if len(s) <= 40 else s[:37] + "..."


# --- motions under way at the start ----------------------------------------

def first_crossing(workspace: Workspace, modules: Sequence[Module]) -> tuple[str, str] | None:
    """A moving module whose rest of path is not clear of another module
    (standing where it is, or sweeping its own rest of path), with that
    module; or None. Motions under way are moves in progress: the planning
    state is consistent only if each sweeps clear of all the others (§3.3)."""
    placed = [Obstacle(m, Sweep(m.path) if m.path is not None else Stand(m.at)) for m in modules]
    for m in modules:
        if m.path is None:
            continue
        others = [ob for ob in placed if ob.module.id != m.id]
        if not path_clear(workspace, m, others, m.path):
            for ob in others:
                if not path_clear(workspace, m, [ob], m.path):
                    return (m.id, ob.module.id)
    return None


# --- shadows overlapping at the start, in O(n log n) ------------------------

Tagged = tuple[str, Rect, Edge]


def first_overlap(shadows: Sequence[Tagged]) -> tuple[str, str] | None:
    """Some pair of ids whose shadows overlap, or None.

    Shadows are edge-anchored boxes, which makes an all-pairs test needless:
    two shadows on the same edge overlap iff their extents along that edge
    do (both contain the edge); shadows on opposite edges are disjoint
    interval families swept together; a vertical strip (south/north cable)
    and a horizontal one (east/west) overlap iff one dominates the other in
    two keys, a maximum sweep.
    """
    if len(shadows) <= 12:  # all pairs is cheaper than the sorts for small cells
        for i, a in enumerate(shadows):
            for b in shadows[i + 1:]:
                if a[1].overlaps(b[1]):
                    return (a[0], b[0])
        return None
    by_edge: dict[Edge, list[Tagged]] = {e: [] for e in Edge}
    for s in shadows:
        by_edge[s[2]].append(s)
    for edge in Edge:
        hit = _same_edge(by_edge[edge], vertical=edge in (Edge.SOUTH, Edge.NORTH))
        if hit:
            return hit
    hit = _opposite(by_edge[Edge.SOUTH], by_edge[Edge.NORTH], vertical=True)
    hit = hit or _opposite(by_edge[Edge.WEST], by_edge[Edge.EAST], vertical=False)
    if hit:
        return hit
    for v_edge in (Edge.SOUTH, Edge.NORTH):
        for h_edge in (Edge.EAST, Edge.WEST):
            hit = _dominance(by_edge[v_edge], by_edge[h_edge], v_edge, h_edge)
            if hit:
                return hit
    return None


def _span(r: Rect, vertical: bool) -> tuple[float, float]:
    return (r.x0, r.x1) if vertical else (r.y0, r.y1)


def _same_edge(group: list[Tagged], vertical: bool) -> tuple[str, str] | None:
    ordered = sorted(group, key=lambda s: _span(s[1], vertical)[0])
    for a, b in zip(ordered, ordered[1:]):
        if a[1].overlaps(b[1]):
            return (a[0], b[0])
    return None


def _opposite(low: list[Tagged], high: list[Tagged], vertical: bool) -> tuple[str, str] | None:
    # Each family is pairwise disjoint along the edge (checked before), so the
    # pairs whose spans overlap form a merge of two sorted interval lists.
    lo = sorted(low, key=lambda s: _span(s[1], vertical)[0])
    hi = sorted(high, key=lambda s: _span(s[1], vertical)[0])
    i = j = 0
    while i < len(lo) and j < len(hi):
        a, b = lo[i], hi[j]
        if a[1].overlaps(b[1]):
            return (a[0], b[0])
        if _span(a[1], vertical)[1] <= _span(b[1], vertical)[1]:
            i += 1
        else:
            j += 1
    return None


def _dominance(verticals: list[Tagged], horizontals: list[Tagged], v_edge: Edge, h_edge: Edge) -> tuple[str, str] | None:
    # A strip from the south edge [x0,x1]x[0,t] meets one from the east edge
    # [a,W]x[b0,b1] (by more than LENGTH each way, tolerance.py) iff
    # x1 > a + LENGTH and t > b0 + LENGTH (each strip is longer than LENGTH
    # across itself); the other three pairings are the same test with a
    # coordinate mirrored (negated).
    def vkey(r: Rect) -> tuple[float, float]:
        kx = r.x1 if h_edge is Edge.EAST else -r.x0
        ky = r.y1 if v_edge is Edge.SOUTH else -r.y0
        return (kx, ky)

    def hkey(r: Rect) -> tuple[float, float]:
        ka = r.x0 if h_edge is Edge.EAST else -r.x1
        kb = r.y0 if v_edge is Edge.SOUTH else -r.y1
        return (ka, kb)

    vs = sorted(((vkey(s[1]), s) for s in verticals), key=lambda e: -e[0][0])
    hs = sorted(((hkey(s[1]), s) for s in horizontals), key=lambda e: -e[0][0])
    best: tuple[float, Tagged] | None = None
    i = 0
    for (ka, kb), h in hs:
        while i < len(vs) and vs[i][0][0] > ka + LENGTH:
            if best is None or vs[i][0][1] > best[0]:
                best = (vs[i][0][1], vs[i][1])
            i += 1
        if best is not None and best[0] > kb + LENGTH:
            return (best[1][0], h[0])
    return None
