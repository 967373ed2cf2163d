"""Trace events both ways: one table, from_json the inverse of to_json, tied to the spec's Next."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tether.model.events import EVENTS, NAMES, Commit, EventError, Quiesce, Start, from_json

SPEC = Path(__file__).resolve().parents[1] / "spec" / "Workcell.tla"

names = st.text(st.characters(min_codepoint=33, max_codepoint=0x2FF), min_size=1, max_size=8)
times = st.floats(0, 1e7, allow_nan=False)
coords = st.floats(-1e5, 1e5, allow_nan=False)
points = st.tuples(coords, coords)
STRATEGY = {"time": times, "number": st.floats(-1e7, 1e7, allow_nan=False), "name": names, "text": st.text(max_size=20),
            "int": st.integers(-10**6, 10**6), "point": points,
            "path": st.lists(points, min_size=1, max_size=4).map(tuple),
            "names": st.lists(names, max_size=3).map(tuple), "owner": st.none() | names,
            "waiting": st.lists(st.tuples(names, st.text(max_size=20)), max_size=3).map(tuple),
            "places": st.dictionaries(names, points, max_size=4).map(lambda d: tuple(d.items()))}


def events():
    def build(kind):
        parts = [STRATEGY[r.rstrip("?")] if not r.endswith("?") else st.none() | STRATEGY[r.rstrip("?")]
                 for r in kind.readers]
        return st.tuples(*parts).map(lambda values: kind.cls(*values))
    return st.one_of([build(k) for k in EVENTS.values()])


@given(events())
def test_from_json_is_the_inverse_of_to_json(event):
    text = json.dumps(event.to_json())
    assert from_json(json.loads(text)) == event
    assert json.loads(text)["action"] == NAMES[type(event)]


def spec_actions() -> set[str]:
    """The actions of the spec's Next: the disjuncts of Scheduler and Environment."""
    text = SPEC.read_text()
    found = set()
    for part in ("Scheduler", "Environment"):
        body = re.search(rf"^{part} ==\n((?:    .*\n)+)", text, re.M).group(1)
        found |= set(re.findall(r"\\E \w+ \\in \w+ : (\w+)\(", body))
    return found


def test_the_table_names_every_action_of_the_spec_and_nothing_else():
    actions = spec_actions()
    assert actions == {"RejectRequest", "CommitMove", "StartMove", "SubmitRequest", "AdvanceMove", "CompleteMove",
                       "LeaveProcess", "CancelRequest"}
    recorded = {k.spec for k in EVENTS.values() if k.spec is not None}
    # A motion passing its cells (the spec's AdvanceMove, with Stepping) is
    # no event: where a moving module is follows from its Start's time.
    assert recorded == actions - {"AdvanceMove"}
    assert [name for name, k in EVENTS.items() if k.spec is None] == ["Quiesce", "Halt"]   # a run's last words


def test_optional_fields_may_be_left_out():
    e = from_json({"t": 0.0, "action": "Commit", "move": "v1", "request": "r1", "module": "m1",
                   "path": [[1, 2], [3, 4]], "precedence": -1})
    assert e == Commit(0.0, "v1", "r1", "m1", ((1.0, 2.0), (3.0, 4.0)), -1)
    assert from_json({"t": 1, "action": "Start", "move": "v1", "seq": 7}) == Start(1.0, "v1")   # extra fields ignored
    assert from_json({"t": 2, "action": "Quiesce", "waiting": ["r2"]}) == Quiesce(2.0, (("r2", ""),))


@pytest.mark.parametrize("obj,words", [
    ([1, 2], "must be a JSON object"),
    ({"t": 0, "action": "Teleport"}, "unknown action 'Teleport'"),
    ({"action": "Leave", "process": "p"}, "required field 't' is missing"),
    ({"t": -1, "action": "Leave", "process": "p"}, "field 't' must not be negative"),
    ({"t": 10 ** 400, "action": "Leave", "process": "p"}, "field 't' must be a finite number"),
    ({"t": 0, "action": "Leave", "process": ""}, "field 'process' must be a non-empty string"),
    ({"t": 0, "action": "Complete", "move": "v", "module": "m", "at": [1], "owner": None}, "field 'at' must be a pair"),
    ({"t": 0, "action": "Complete", "move": "v", "module": "m", "at": [1, 2], "owner": 3}, "field 'owner'"),
    ({"t": 0, "action": "Commit", "move": "v", "request": "r", "module": "m", "path": [], "precedence": 1},
     "field 'path' must be a non-empty list"),
    ({"t": 0, "action": "Commit", "move": "v", "request": "r", "module": "m", "path": [[0, 0]], "precedence": 1.5},
     "field 'precedence' must be an integer"),
    ({"t": 0, "action": "Submit", "request": "r", "process": "p", "module": "m", "to": [0, 0], "attributes": [1]},
     "field 'attributes' must be a list of strings"),
])
def test_malformed_events_name_the_field(obj, words):
    with pytest.raises(EventError, match=re.escape(words)):
        from_json(obj)
