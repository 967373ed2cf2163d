"""Conformance: the model's scheduler, on the spec's grid, against TLC's state graph.

For a configuration of spec/ (an MC module and its constants), TLC explores
every reachable state and dumps the graph (``-dump dot,actionlabels -fp
0``). We parse it, and at every TLC state s:

1. build the model state that s describes (:func:`concretize`), check that
   the abstraction function maps it back to s (:func:`abstract`), and
2. compute every successor the model allows — every enabled scheduler
   action with every choice of its parameters (tether.model.policy's
   ``enabled_actions``), and every environment action (a request arriving,
   a motion finishing) — mapped through the abstraction;
3. the set of (action, successor) pairs must equal TLC's edges out of s.

Then random runs of the model from TLC's initial state: every step must
be an edge of the graph, first with every enabled action a candidate
(:func:`random_runs`), then with the scheduler's steps taken by the
deployed policy itself, offline and the daemon's settings, memo and all
(:func:`policy_runs`).

:func:`abstract` is the one abstraction function, used here and by the
tests that drive the model through random runs.
"""

from __future__ import annotations

import random
import re
import shutil
import sys
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path

from tether.model.attributes import parse_attributes
from tether.model.events import Commit, Notify
from tether.verify.grid import Grid, GridGeometry, cell_of
from tether.model.kinematics import Profile
from tether.model.engine import REALTIME, Settings, control_cycle
from tether.model.policy import apply, enabled_actions
from tether.model.search import answer_now
from tether.model.scheduler import (ModuleRecord, Move, RequestRecord, State, Status, Step, cancel_request,
                                    complete_move, leave_process, ownership_order, retire, submit_request)
from tether.model.world import Request
from tether.model.errors import TetherError
from tether.verify import spec_dir, tlc

CONFIGURATIONS = ("MC2", "MC3", "MCEdge", "MCOwn", "MCLeave", "MCPrec", "MCOwnDisplace", "MCRoute", "MCLowest",
                  "MCFair", "MC2Step", "MCPrecStep", "MCEdgeStep", "MCOwnDisplaceStep")
PROFILE = Profile.from_pairs([[1.0, 1.0]])   # 1 cell/s, 1 cell/s²: a cell takes between 1 and 2 s
NOW = 100.0   # the instant every state is looked at: moves in progress started before it


class ConformanceError(TetherError):
    pass


# --- TLA+ values as TLC prints them -----------------------------------------------

@dataclass(frozen=True)
class Rec:
    """A TLA+ record (or a function with string domain)."""

    items: tuple[tuple[str, object], ...]

    def __getitem__(self, key: str) -> object:
        for k, v in self.items:
            if k == key:
                return v
        raise KeyError(key)


_TOKEN = re.compile(r'\s*(<<|>>|\|->|:>|@@|[\[\]{}(),]|"(?:[^"\\]|\\.)*"|-?\d+|TRUE|FALSE|[A-Za-z_][A-Za-z0-9_]*)')


def parse_value(text: str) -> object:
    """TLC's printed value -> Python: int, str, bool, tuple, frozenset, Rec."""
    tokens = _tokens(text)
    value, k = _value(tokens, 0)
    if k != len(tokens):
        raise ConformanceError(f"trailing text in a TLC value: {tokens[k:k + 5]}")
    return value


def _tokens(text: str) -> list[str]:
    out, pos = [], 0
    text = text.strip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m:
            raise ConformanceError(f"cannot read a TLC value at {text[pos:pos + 30]!r}")
        out.append(m.group(1))
        pos = m.end()
        while pos < len(text) and text[pos].isspace():
            pos += 1
    return out


def _value(t: list[str], k: int) -> tuple[object, int]:
    tok = t[k]
    if tok == "<<":
        items, k = _items(t, k + 1, ">>")
        return tuple(items), k
    if tok == "{":
        items, k = _items(t, k + 1, "}")
        return frozenset(items), k
    if tok == "[":
        pairs = []
        k += 1
        while t[k] != "]":
            key = t[k]
            assert t[k + 1] == "|->", t[k:k + 3]
            v, k = _value(t, k + 2)
            pairs.append((key, v))
            if t[k] == ",":
                k += 1
        return Rec(tuple(sorted(pairs))), k + 1
    if tok == "(":  # (a :> x @@ b :> y): a function
        pairs = []
        k += 1
        while t[k] != ")":
            a, k = _value(t, k)
            assert t[k] == ":>"
            v, k = _value(t, k + 1)
            pairs.append((a, v))
            if t[k] == "@@":
                k += 1
        return Rec(tuple(sorted(pairs))), k + 1
    if tok in ("TRUE", "FALSE"):
        return tok == "TRUE", k + 1
    if tok.startswith('"'):
        return tok[1:-1].replace('\\"', '"').replace("\\\\", "\\"), k + 1
    if re.fullmatch(r"-?\d+", tok):
        return int(tok), k + 1
    return tok, k + 1


def _items(t: list[str], k: int, close: str) -> tuple[list, int]:
    items = []
    while t[k] != close:
        v, k = _value(t, k)
        items.append(v)
        if t[k] == ",":
            k += 1
    return items, k + 1


def parse_state(label: str) -> dict[str, object]:
    """A dot node label ("/\\ var = value" lines) -> {var: value}."""
    state: dict[str, object] = {}
    for chunk in re.split(r"(?:^|\n)/\\ ", label):
        if chunk.strip():
            name, _, value = chunk.partition(" = ")
            state[name.strip()] = parse_value(value)
    return state


_NODE = re.compile(r'^(-?\d+) \[label="(.*)"(?:,style = filled)?\];?$')
_EDGE = re.compile(r'^(-?\d+) -> (-?\d+) \[label="(\w+)"')


@dataclass
class Graph:
    states: dict[str, dict]                       # node id -> variables
    edges: dict[str, set[tuple[str, str]]]        # node id -> {(action, target id)}
    initial: list[str]
    constants: Rec


def parse_dot(text: str, constants: Rec) -> Graph:
    states, edges, initial = {}, {}, []
    for line in text.splitlines():
        m = _EDGE.match(line)
        if m:
            edges.setdefault(m.group(1), set()).add((m.group(3), m.group(2)))
            continue
        m = _NODE.match(line)
        if m:
            label = m.group(2).replace('\\"', '"').replace("\\n", "\n").replace("\\\\", "\\")
            states[m.group(1)] = parse_state(label)
            if "style = filled" in line:
                initial.append(m.group(1))
    return Graph(states, edges, initial, constants)


# --- running TLC on a configuration ----------------------------------------------

def explore(name: str, progress=sys.stderr) -> Graph:
    """TLC on spec/<name>.tla with the constants of <name>.cfg, safety only, graph dumped."""
    spec = spec_dir()
    cfg = (spec / f"{name}.cfg").read_text()
    keep = [ln for ln in cfg.splitlines() if not ln.startswith(("INVARIANT", "PROPERTY"))]
    work = Path(tempfile.mkdtemp(prefix="tether-conf-"))
    try:
        for f in spec.glob("*.tla"):
            shutil.copy(f, work / f.name)
        (work / f"Conf{name}.tla").write_text(
            f"---- MODULE Conf{name} ----\nEXTENDS {name}\n"
            'ASSUME PrintT(<<"tether-constants", [width |-> Width, height |-> Height, cable |-> Cable, '
            "request |-> Request, process |-> Process, leaving |-> Leaving, cancelling |-> Cancelling, "
            "ageing |-> Ageing, patience |-> Patience, reissue |-> Reissue, stepping |-> Stepping]>>)\n====\n")
        (work / f"Conf{name}.cfg").write_text("\n".join(keep) + "\nINVARIANT TypeOKInv\n")
        result = tlc.run_tlc(work / f"Conf{name}.tla", work / f"Conf{name}.cfg", workers=1,
                             args=["-deadlock", "-dump", "dot,actionlabels", str(work / "graph"), "-fp", "0"],
                             progress=progress)
        if result.result != "ok":
            raise ConformanceError(f"TLC on {name}: {result.result}: {result.meaning}")
        out = result.output
        start = out.index('<< "tether-constants"')
        constants = parse_value(_balanced(out[start:]))[1]
        return parse_dot((work / "graph.dot").read_text(), constants)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _balanced(text: str) -> str:
    depth, k = 0, 0
    while k < len(text):
        if text.startswith("<<", k):
            depth += 1
            k += 2
            continue
        if text.startswith(">>", k):
            depth -= 1
            k += 2
            if depth == 0:
                return text[:k]
            continue
        k += 1
    raise ConformanceError("unbalanced constants in TLC's output")


# --- the abstraction function and its inverse ----------------------------------------

@dataclass
class Setting:
    """The configuration's constants, as the model sees them."""

    modules: list[int]
    grid: Grid
    requests: dict[str, Rec]
    processes: tuple[str, ...] = ()   # those that may leave (Leaving), else none
    cancelling: bool = False          # processes may withdraw requests (Cancelling)
    patience: int | None = None       # the ageing rule's Patience (Ageing), else None
    reissue: bool = False             # a finished request may be sent again (Reissue)
    stepping: bool = False            # motions advance cell by cell (Stepping)
    now: float = NOW
    geometry: GridGeometry = field(init=False)

    def __post_init__(self) -> None:
        self.geometry = GridGeometry(self.grid)

    @staticmethod
    def of(constants: Rec) -> Setting:
        cable = constants["cable"]
        modules = list(range(1, len(cable) + 1))
        grid = Grid(constants["width"], constants["height"], {str(m): cable[m - 1] for m in modules})
        requests = {r["id"]: r for r in constants["request"]}
        leaving = tuple(sorted(constants["process"])) if constants["leaving"] else ()
        return Setting(modules, grid, requests, leaving, bool(constants["cancelling"]),
                       constants["patience"] if constants["ageing"] else None, bool(constants["reissue"]),
                       bool(constants["stepping"]))

    def elapsed(self, path: tuple, cells: int) -> float:
        """How long after its start a motion along path has passed ``cells``
        cells of it (the spec's moveProgress), by the model's kinematics: at
        a via point, the sum path_time makes; inside a segment, the instant
        its profile covers the distance (to the last bit)."""
        t, done = 0.0, 0
        for p, q in zip(path, path[1:]):
            d = float(abs(q[0] - p[0]) + abs(q[1] - p[1]))
            if cells < done + d:
                want, lo, hi = cells - done, 0.0, PROFILE.segment_time(d)
                for _ in range(200):
                    mid = (lo + hi) / 2
                    if PROFILE.distance_at(d, mid) < want:
                        lo = mid
                    else:
                        hi = mid
                return t + hi
            t += PROFILE.segment_time(d)
            done += int(d)
        return t

    def progress(self, state: State, mv: Move) -> int:
        """The spec's moveProgress of a move in progress: how many cells of
        its path the model's module has passed at ``now``."""
        try:
            at = cell_of(state.position(mv.module, self.now))
        except ValueError as exc:   # between two cells: the spec has no such state
            raise ConformanceError(f"module {mv.module} part-way between cells: {exc}") from None
        cells = self.grid.cell_seq(mv.path)
        if at not in cells:
            raise ConformanceError(f"module {mv.module} at {at} is not on its path {mv.path}")
        return cells.index(at)


_STATUS = {"queued": Status.QUEUED, "done": Status.DONE, "rejected": Status.REJECTED,
           "cancelled": Status.CANCELLED}


def concretize(s: dict, setting: Setting) -> State:
    """The model state that TLC state s describes."""
    # Sequence numbers: in an order that keeps the order of every one of the
    # spec's orders of sending (ownershipOrder, and queueOrder with Ageing;
    # all are orders of one sending), the rest after; only those orders mean
    # anything to the scheduler's actions. The queues hold their requests
    # in that order.
    ranked = _merged([seq for seq in s["ownershipOrder"]] + [seq for seq in s["queueOrder"]])
    ranked += sorted(rid for rid in setting.requests if rid not in ranked)
    rank = {rid: k for k, rid in enumerate(ranked)}
    records, moves = {}, {}
    for k in setting.modules:
        mid, i = str(k), k - 1
        path = tuple(tuple(c) for c in s["movePath"][i])
        vid = None
        if path:
            vid = f"spec-{k}"  # never one commit_move hands out (v<n>)
            started = setting.now - setting.elapsed(path, s["moveProgress"][i]) if s["moveStarted"][i] else None
            moves[vid] = Move(vid, s["moveRequest"][i], mid, path, s["movePrec"][i], 0, 0.0, 0.0, started=started)
        owner = s["moduleOwner"][i]
        records[mid] = ModuleRecord(mid, tuple(s["modulePos"][i]), None if owner == "nobody" else owner, vid,
                          tuple(sorted(s["ownerQueue"][i], key=rank.get)),
                          tuple(sorted(s["othersQueue"][i], key=rank.get)))
    requests, inbox = {}, []
    for seq, rid in enumerate(ranked):
        r = setting.requests[rid]
        st = s["requestState"][rid]
        if st == "new":
            continue
        attrs = parse_attributes(sorted(r["attrs"]))
        attrs = frozenset() if isinstance(attrs, str) else attrs
        if st == "committed":
            own = records[str(r["module"])].move
            status = Status.MOVING if own and moves[own].started is not None and moves[own].request == rid \
                else Status.COMMITTED
        elif st in ("illegal", "arrived"):
            status = Status.PENDING
            inbox.append(rid)
        else:
            status = _STATUS[st]
        requests[rid] = RequestRecord(rid, seq + 1, r["process"], str(r["module"]), tuple(r["dest"]), attrs,
                              tuple(sorted(r["attrs"])), status,
                              reason="illegal" if st == "illegal" else None,
                              moves=tuple(v for v, mv in moves.items() if mv.request == rid),
                              passed=s["requestAge"][rid])
    return State(records, requests, moves, PROFILE, precedence=s["precIndex"], next_request=len(ranked) + 1,
                 next_move=len(moves) + 1, inbox=tuple(inbox), left=frozenset(s["processLeft"]))


def _merged(orders: list[tuple[str, ...]]) -> list[str]:
    """One order of the ids that keeps each of ``orders`` (they must agree),
    ties by id."""
    before: dict[str, set[str]] = {}
    for seq in orders:
        for k, rid in enumerate(seq):
            before.setdefault(rid, set()).update(seq[:k])
    out: list[str] = []
    while len(out) < len(before):
        ready = sorted(rid for rid, b in before.items() if rid not in out and b <= set(out))
        if not ready:
            raise ConformanceError(f"the spec's orders of sending disagree: {orders}")
        out.append(ready[0])
    return out


def abstract(state: State, setting: Setting, notified: frozenset[str]) -> tuple:
    """The abstraction function: a model state, with the requests whose
    processes the model has notified so far (its Notify events: the spec's
    ``notified`` is what was sent, which no model state records), -> the
    spec's variables (canonical, hashable)."""
    mods = [str(k) for k in setting.modules]
    queued = state.queued() if setting.patience is not None else []   # oldest first; queueOrder is kept with Ageing only
    def move(mid):
        u = state.modules[mid]
        return state.moves[u.move] if u.move else None
    req_state = []
    for rid in sorted(setting.requests):
        e = state.requests.get(rid)
        if e is None:
            st = "new"
        elif e.status is Status.PENDING:
            st = "illegal" if e.reason else "arrived"
        elif e.status in (Status.COMMITTED, Status.MOVING):
            st = "committed"
        else:
            st = e.status.value
        req_state.append((rid, st))
    return (
        ("modulePos", tuple(tuple(int(c) for c in state.modules[m].at) for m in mods)),
        ("moduleOwner", tuple(state.modules[m].owner or "nobody" for m in mods)),
        ("movePath", tuple(tuple(tuple(int(c) for c in p) for p in move(m).path) if move(m) else () for m in mods)),
        ("moveStarted", tuple(bool(move(m) and move(m).started is not None) for m in mods)),
        ("movePrec", tuple(move(m).precedence if move(m) else 0 for m in mods)),
        ("moveRequest", tuple(move(m).request if move(m) else "none" for m in mods)),
        ("moveProgress", tuple(setting.progress(state, move(m)) if move(m) and move(m).started is not None else 0
                               for m in mods)),
        ("ownerQueue", tuple(frozenset(state.modules[m].owner_queue) for m in mods)),
        ("othersQueue", tuple(frozenset(state.modules[m].others_queue) for m in mods)),
        ("queueOrder", tuple(tuple(e.id for e in queued if e.module == m) for m in mods)),
        ("requestState", tuple(req_state)),
        ("precIndex", state.precedence),
        ("notified", frozenset(notified)),
        ("requestAge", tuple((rid, state.requests[rid].passed if setting.patience is not None and rid in state.requests
                              else 0) for rid in sorted(setting.requests))),
        ("ownershipOrder", tuple(tuple(e.id for e in ownership_order(state, m)) for m in mods)),
        ("processLeft", frozenset(state.left)),
    )


def canonical(s: dict) -> tuple:
    """A parsed TLC state in the abstraction's canonical form."""
    def fn(v):  # a function on modules prints as a tuple
        return tuple(v)
    return (
        ("modulePos", tuple(tuple(c) for c in s["modulePos"])),
        ("moduleOwner", fn(s["moduleOwner"])),
        ("movePath", tuple(tuple(tuple(c) for c in p) for p in s["movePath"])),
        ("moveStarted", fn(s["moveStarted"])),
        ("movePrec", fn(s["movePrec"])),
        ("moveRequest", fn(s["moveRequest"])),
        ("moveProgress", fn(s["moveProgress"])),
        ("ownerQueue", fn(s["ownerQueue"])),
        ("othersQueue", fn(s["othersQueue"])),
        ("queueOrder", tuple(tuple(seq) for seq in s["queueOrder"])),
        ("requestState", tuple(sorted(s["requestState"].items))),
        ("precIndex", s["precIndex"]),
        ("notified", s["notified"]),
        ("requestAge", tuple(sorted(s["requestAge"].items))),
        ("ownershipOrder", tuple(tuple(seq) for seq in s["ownershipOrder"])),
        ("processLeft", s["processLeft"]),
    )


# --- successors -------------------------------------------------------------------

def notified_by(step: Step, notified: frozenset[str]) -> frozenset[str]:
    """``notified`` and the requests a step's Notify events name."""
    sent = {ev.request for ev in step.events if isinstance(ev, Notify)}
    return notified | sent if sent else notified


def successors(state: State, setting: Setting,
               notified: frozenset[str] = frozenset()) -> list[tuple[str, State, frozenset[str]]]:
    """Every step the model allows from state: the scheduler's enabled actions
    with all their parameters, and the environment's; each with its action's
    name and the requests notified once it is taken."""
    geo, now = setting.geometry, setting.now
    out = []

    def took(name: str, step: Step, sent: frozenset[str] = notified) -> None:
        out.append((name, step.state, notified_by(step, sent)))
    for action in enabled_actions(state, geo, now, setting.patience):
        step = apply(state, action, now, geo)
        assert step.enabled, (action, step.why)
        took(action.name, step)
    for rid, r in sorted(setting.requests.items()):
        again = state
        if rid in state.requests and setting.reissue:   # sent again: the finished request leaves first
            again, _ = retire(state, [rid])
        if rid not in again.requests:
            req = Request(r["process"], str(r["module"]), tuple(r["dest"]), tuple(sorted(r["attrs"])), id=rid)
            step = submit_request(again, req, now, geo.inside)
            if step.enabled:   # a request sent (again) has not been notified of this sending's end
                took("SubmitRequest", step, notified - {rid})
    for vid, mv in state.moves.items():
        if mv.started is None:
            continue
        k = setting.progress(state, mv) if setting.stepping else None
        if k is not None and k < len(setting.grid.cell_seq(mv.path)) - 1:   # one cell further: as if started earlier
            moved = replace(mv, started=now - setting.elapsed(mv.path, k + 1))
            took("AdvanceMove", Step(replace(state, moves={**state.moves, vid: moved})))
        else:
            took("CompleteMove", complete_move(state, vid, now))
    for p in setting.processes:
        step = leave_process(state, p, now)
        if step.enabled:
            took("LeaveProcess", step)
    if setting.cancelling:
        for rid, e in sorted(state.requests.items()):
            step = cancel_request(state, rid, e.process, now)
            if step.enabled:
                took("CancelRequest", step)
    return out


@dataclass
class Report:
    name: str
    states: int
    edges: int
    matched: int
    problems: list[str]

    @property
    def ok(self) -> bool:
        return not self.problems


def check(graph: Graph, name: str = "", limit: int = 10, succ=successors) -> Report:
    """Part (1) of the conformance check: at every TLC state, model == TLC."""
    setting = Setting.of(graph.constants)
    canon = {sid: canonical(s) for sid, s in graph.states.items()}
    problems: list[str] = []
    edges = matched = 0
    for sid, s in graph.states.items():
        model_state = concretize(s, setting)
        notified = frozenset(s["notified"])
        back = abstract(model_state, setting, notified)
        if back != canon[sid]:
            problems.append(f"state {sid}: the abstraction of its concretization differs:\n" + _diff(canon[sid], back))
            continue
        want = {(a, canon[t]) for a, t in graph.edges.get(sid, ())}
        got = {(a, abstract(n, setting, nn)) for a, n, nn in succ(model_state, setting, notified)}
        edges += len(want)
        matched += len(want & got)
        if want != got:
            problems.append(_explain(sid, canon[sid], want - got, got - want))
        if len(problems) >= limit:
            break
    return Report(name, len(graph.states), edges, matched, problems)


def _diff(a: tuple, b: tuple) -> str:
    """The variables a step changes: before, then after."""
    return "\n".join(f"    {k}: before {va!r}\n    {'':{len(k)}}  after  {vb!r}"
                     for (k, va), (_, vb) in zip(a, b) if va != vb)


def _explain(sid, s, missing, extra) -> str:
    lines = [f"state {sid}:"]
    for a, t in sorted(missing, key=str):
        lines.append(f"  TLC has {a} -> a state the model does not reach:\n{_diff(s, t)}")
    for a, t in sorted(extra, key=str):
        lines.append(f"  the model takes {a} -> a state TLC does not have:\n{_diff(s, t)}")
    return "\n".join(lines)


class Walker:
    """Drives the model from TLC's initial state, checking every step is an edge.

    Used by the random runs below and by the Hypothesis state machine in
    tests/test_conformance.py (which shrinks a failing run to a minimal one).
    """

    def __init__(self, graph: Graph) -> None:
        self.graph = graph
        self.setting = Setting.of(graph.constants)
        self.by_canon = {canonical(s): sid for sid, s in graph.states.items()}
        self.visited: set[tuple[str, str, str]] = set()
        self.total = sum(len(v) for v in graph.edges.values())
        self.reset()

    def reset(self) -> None:
        sid = self.graph.initial[0]
        self.sid = sid
        self.state = concretize(self.graph.states[sid], self.setting)
        self.notified = frozenset(self.graph.states[sid]["notified"])

    def options(self) -> list[tuple[str, State, frozenset[str]]]:
        return successors(self.state, self.setting, self.notified)

    def take(self, label: str, nxt: State, notified: frozenset[str]) -> None:
        seen = abstract(nxt, self.setting, notified)
        target = self.by_canon.get(seen)
        if target is None or (label, target) not in self.graph.edges.get(self.sid, set()):
            raise ConformanceError(f"the model's {label} from TLC state {self.sid} is not an edge of TLC's graph:\n"
                                   + _diff(canonical(self.graph.states[self.sid]), seen))
        self.visited.add((self.sid, label, target))
        self.sid, self.state, self.notified = target, nxt, notified

    def cycle(self, settings: Settings, memo: dict) -> list[str]:
        """One control cycle of the deployed policy (policy.advance with the
        engine's settings and its memo kept across cycles), every action it
        takes checked to be an edge of TLC's graph; the actions' names (a
        commit of more than one move also as "cascade")."""
        taken: list[tuple[str, Step]] = []
        control_cycle(self.state, self.setting.geometry, self.setting.now, settings, memo,
                      observe=lambda name, step: taken.append((name, step)))
        names = []
        for name, step in taken:
            self.take(name, step.state, notified_by(step, self.notified))
            names.append(name)
            if sum(isinstance(ev, Commit) for ev in step.events) > 1:
                names.append("cascade")
        return names

    @property
    def coverage(self) -> float:
        return len(self.visited) / self.total if self.total else 1.0


def random_runs(graph: Graph, runs: int = 200, depth: int = 40, seed: int = 0) -> Walker:
    """Part (2) without shrinking: seeded random runs of the model; returns the walker (coverage)."""
    rng = random.Random(seed)
    w = Walker(graph)
    for _ in range(runs):
        w.reset()
        for _ in range(depth):
            opts = w.options()
            if not opts:
                break
            w.take(*rng.choice(opts))
    return w


ENVIRONMENT = ("SubmitRequest", "AdvanceMove", "CompleteMove", "LeaveProcess", "CancelRequest")


def policy_runs(graph: Graph, settings: Settings, runs: int = 100, depth: int = 30, seed: int = 0) -> tuple[Walker, dict]:
    """Seeded random runs in which the environment's steps are chosen at
    random and the scheduler's are the deployed policy's: its control
    cycles, with its memo kept across them (and, when it defers, the
    searches it leaves answered now and then late, between other steps).
    Every action must be an edge of TLC's graph. Returns the walker and a
    count of the actions the policy took, by name."""
    rng = random.Random(seed)
    w = Walker(graph)
    if w.setting.patience is not None:   # the spec's Patience: the policy's must be the same
        settings = replace(settings, patience=w.setting.patience)
    took: dict[str, int] = {}
    for _ in range(runs):
        w.reset()
        memo: dict = {}
        for _ in range(depth):
            if rng.random() < 0.4:
                for name in w.cycle(settings, memo):
                    took[name] = took.get(name, 0) + 1
                continue
            if settings.defer and rng.random() < 0.5:
                answer_now(memo, w.state, w.setting.geometry)
            env = [o for o in w.options() if o[0] in ENVIRONMENT]
            if not env:
                continue
            w.take(*rng.choice(env))
    return w, took


def main(argv: Iterable[str] | None = None) -> int:
    args = list(argv or sys.argv[1:])
    fail_fast = "--fail-fast" in args   # stop at the first configuration that differs (a mutant's hunt)
    names = [a for a in args if a != "--fail-fast"] or list(CONFIGURATIONS)
    failed = False
    print(f"{'configuration':<14} {'states':>7} {'edges':>7} {'matched':>8} {'random-run coverage':>20}  result")
    for name in names:
        graph = explore(name, progress=None)
        rep = check(graph, name)
        try:
            cov = f"{random_runs(graph).coverage:.1%}"
            for settings in (Settings(), REALTIME):   # the drivers' policy and the daemon's
                policy_runs(graph, settings)
        except ConformanceError as exc:
            cov, rep.problems = "-", rep.problems + [str(exc)]
        print(f"{name:<14} {rep.states:>7} {rep.edges:>7} {rep.matched:>8} {cov:>20}  "
              f"{'conforms' if rep.ok else 'DIFFERS'}")
        for p in rep.problems:
            print(p)
        failed |= not rep.ok
        if failed and fail_fast:
            break
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
