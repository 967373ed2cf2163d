"""Scenario loading: good documents load, every bad one names its field."""

from __future__ import annotations

import copy
import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tether.model.errors import ScenarioError
from tether.model.scenario import load_scenario, scenario_from_json
from tether.model.world import Edge

GOOD = {
    "workspace": {"width": 1200, "height": 900, "clearance": 2},
    "modules": [
        {"id": "m1", "size": [150, 150], "cable": "south", "at": [200, 300],
         "tool": [0, 0], "path": [[200, 300], [600, 300]]},
        {"id": "m2", "size": [120, 100], "cable": "north", "at": [900, 600], "tool": [10, -5]},
        {"id": "m3", "size": [100, 100], "cable": "east", "at": [1000, 150]},
    ],
    "profile": [[2000, 400], [1000, 800]],
    "requests": [{"process": "p1", "module": "m1", "to": [600, 300], "attributes": ["notify"]}],
}


def with_change(path: list, value):
    doc = copy.deepcopy(GOOD)
    node = doc
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return doc


def test_good_document_loads_into_frozen_values():
    s = load_scenario(GOOD)
    assert [m.id for m in s.modules] == ["m1", "m2", "m3"]
    m2 = s.module("m2")
    assert m2.cable is Edge.NORTH and m2.tool == (10.0, -5.0) and m2.path is None
    assert s.module("m1").path == ((200.0, 300.0), (600.0, 300.0))
    assert s.workspace.clearance == 2.0
    assert s.requests[0].attributes == ("notify",)
    with pytest.raises(AttributeError):
        s.modules[0].at = (0, 0)  # frozen


BAD = [
    (["modules", 0, "cable"], "up", "modules[0].cable", "unknown cable edge"),
    (["modules", 1, "size"], [-5, 100], "modules[1].size[0]", "must be positive"),
    (["modules", 1, "size"], [100], "modules[1].size", "pair"),
    (["modules", 2, "at"], [1180, 150], "modules[2].at", "would not fit"),
    (["modules", 1, "id"], "m1", "modules[1].id", "duplicate module id"),
    (["modules", 0, "at"], [200, float("nan")], "modules[0].at[1]", "finite"),
    (["modules", 0, "at"], [200, float("inf")], "modules[0].at[1]", "finite"),
    (["modules", 0, "at"], ["200", 300], "modules[0].at[0]", "expected a number"),
    (["modules", 0, "at"], [True, 300], "modules[0].at[0]", "expected a number"),
    (["modules", 0, "path"], [[201, 300], [600, 300]], "modules[0].path[0]", "starts at"),
    (["modules", 0, "path"], [[200, 300], [1190, 300]], "modules[0].path[1]", "would not fit"),
    (["modules", 0, "path"], [[200, 300]], "modules[0].path", "at least 2"),
    (["modules", 0, "colour"], "red", "modules[0].colour", "unknown field"),
    (["modules", 0, "id"], "", "modules[0].id", "non-empty string"),
    (["modules", 0, "id"], KeyError, "modules[0].id", "missing"),
    (["modules"], [], "modules", "non-empty"),
    (["modules"], {"m1": {}}, "modules", "non-empty JSON array"),
    (["workspace", "width"], 0, "workspace.width", "must be positive"),
    (["workspace", "clearance"], -1, "workspace.clearance", "must not be negative"),
    (["workspace"], KeyError, "workspace", "missing"),
    (["profile"], [], "profile", ""),
    (["profile"], [[2000, 400], [1000, 300]], "profile", ""),
    (["profile"], [[0, 400]], "profile", ""),
    (["requests", 0, "to"], [1, 2, 3], "requests[0].to", "pair"),
    (["requests", 0, "process"], 7, "requests[0].process", "string"),
    (["requests", 0, "attributes"], "notify", "requests[0].attributes", "array"),
]


@pytest.mark.parametrize("path,value,field,words", BAD)
def test_bad_document_names_the_field(path, value, field, words):
    with pytest.raises(ScenarioError) as info:
        load_scenario(with_change(path, value))
    err = info.value
    assert err.field.startswith(field), (err.field, field)
    assert words in str(err)


def test_overlapping_shadows_at_the_start():
    # m4's cable runs south straight through m1's footprint column.
    doc = copy.deepcopy(GOOD)
    doc["modules"].append({"id": "m4", "size": [100, 100], "cable": "south", "at": [250, 600]})
    with pytest.raises(ScenarioError) as info:
        load_scenario(doc)
    assert "overlaps" in str(info.value) and "m4" in str(info.value) and "m1" in str(info.value)


def test_invalid_json_text():
    with pytest.raises(ScenarioError) as info:
        scenario_from_json("{\"workspace\": ")
    assert "not valid JSON" in str(info.value)


def test_json_text_round_trip():
    assert scenario_from_json(json.dumps(GOOD)) == load_scenario(GOOD)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats() | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
    max_leaves=8,
)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


ALL_PATHS = [p for p in _paths(GOOD) if p]


@settings(max_examples=500)
@given(st.sampled_from(ALL_PATHS), json_values)
def test_any_corruption_is_a_scenario_error_or_loads(path, value):
    doc = with_change(list(path), value)
    try:
        s = load_scenario(doc)
    except ScenarioError as err:
        assert err.field and err.message
    else:
        for m in s.modules:
            assert all(math.isfinite(c) for c in m.at + m.size + m.tool)
            assert m.fits(s.workspace)
