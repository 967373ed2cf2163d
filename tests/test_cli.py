"""The command line on hostile input: a clear error and nothing lost, never a traceback.

Every case here was found by trying (issue: "every valid scenario runs and
every bad one gets a clear error"). The process is run for real
(``python -m tether.runtime.cli``), so exit statuses and streams are the
ones a user sees.
"""

from __future__ import annotations

import copy
import io
import json
import subprocess
import sys

import pytest

from tether.model.errors import InternalError
from tether.runtime.cli import Input, serve
from tests.test_schedule import FIGURE1, cell, mod

SIMPLE = cell([mod("m1", "south", (100.5, 150.25))],
              [{"process": "p1", "module": "m1", "to": [400.75, 150.25], "attributes": ["notify"]}])


def run(*args, stdin: bytes | None = None):
    out = subprocess.run([sys.executable, "-m", "tether.runtime.cli", *args], input=stdin,
                         capture_output=True, timeout=120)
    return out.returncode, out.stdout.decode(), out.stderr.decode()


def no_traceback(stderr: str) -> None:
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) <= 1, stderr


def write(tmp_path, name, data) -> str:
    p = tmp_path / name
    p.write_bytes(data if isinstance(data, bytes) else data.encode())
    return str(p)


# --- unreadable input -------------------------------------------------------------

def test_json_nested_100000_deep_is_a_clear_error(tmp_path):
    deep = "[" * 100_000 + "]" * 100_000
    code, out, err = run("schedule", write(tmp_path, "deep.json", deep))
    assert code == 2 and "nested too deeply" in err
    no_traceback(err)
    # in JSON-lines mode it is one bad line; the others are answered
    text = json.dumps(SIMPLE) + "\n" + deep + "\n" + json.dumps(SIMPLE) + "\n"
    code, out, err = run("plan", write(tmp_path, "lines.jsonl", text))
    answers = [json.loads(ln) for ln in out.splitlines()]
    assert code == 1 and len(answers) == 3
    assert answers[0]["path"] and answers[2]["path"]
    assert answers[1]["error"].startswith("line 2: ") and "nested too deeply" in answers[1]["error"]


def test_a_file_that_is_not_utf8_by_name_and_on_stdin(tmp_path):
    data = b'{"workspace": {"width": 1200\xff}}'
    code, out, err = run("plan", write(tmp_path, "latin.json", data))
    assert code == 2 and "is not UTF-8 text (byte 0xff at offset 28)" in err
    no_traceback(err)
    code, out, err2 = run("plan", stdin=data)
    assert code == 2 and "standard input is not UTF-8 text" in err2


@pytest.mark.parametrize("where,field", [
    (("requests", 0, "to", 0), "requests[0].to[0]"),
    (("workspace", "width"), "workspace.width"),
    (("profile", 0, 0), "profile[0][0]"),
])
def test_integers_too_large_for_a_float(tmp_path, where, field):
    doc = copy.deepcopy(SIMPLE)
    target = doc
    for key in where[:-1]:
        target = target[key]
    target[where[-1]] = 10 ** 400
    code, out, err = run("schedule", write(tmp_path, "big.json", json.dumps(doc)))
    assert code == 2 and field in err
    no_traceback(err)


def test_a_trace_time_too_large_for_a_float(tmp_path):
    sc = write(tmp_path, "s.json", json.dumps(SIMPLE))
    trace = '{"t": 1' + "0" * 400 + ', "action": "Submit", "request": "r1"}\n'
    code, out, err = run("validate", sc, write(tmp_path, "t.jsonl", trace))
    assert code == 1 and "field 't' must be a finite number" in out
    no_traceback(err)


# --- JSON lines ---------------------------------------------------------------------

def test_a_bad_first_line_does_not_sink_the_others(tmp_path):
    text = '{"workspace": \n' + json.dumps(SIMPLE) + "\n" + json.dumps(FIGURE1) + "\n"
    code, out, err = run("plan", write(tmp_path, "lines.jsonl", text))
    answers = [json.loads(ln) for ln in out.splitlines()]
    assert code == 1 and len(answers) == 3
    assert answers[0]["error"].startswith("line 1: not valid JSON")
    assert answers[1]["path"][0] == [100.5, 150.25] and "path" in answers[2]


def test_a_pretty_printed_document_is_one_document(tmp_path):
    code, out, err = run("plan", write(tmp_path, "pretty.json", json.dumps(SIMPLE, indent=2)))
    assert code == 0 and json.loads(out)["path"][-1] == [400.75, 150.25]
    broken = json.dumps(SIMPLE, indent=2)[:-3]
    code, out, err = run("plan", write(tmp_path, "broken.json", broken))
    assert code == 2 and out == "" and "not valid JSON" in err


def test_schedule_lines_with_several_scenarios_tags_every_event(tmp_path):
    text = json.dumps(SIMPLE) + "\n{oops\n" + json.dumps(FIGURE1) + "\n"
    code, out, err = run("schedule", "--lines", write(tmp_path, "lines.jsonl", text))
    events = [json.loads(ln) for ln in out.splitlines()]
    assert code == 1
    assert all(isinstance(e, dict) for e in events)          # events, never JSON strings
    assert {e["scenario"] for e in events} == {1, 2, 3}
    assert [e for e in events if e["scenario"] == 2] == [
        {"scenario": 2, "error": events[[e["scenario"] for e in events].index(2)]["error"]}]
    ends = [e for e in events if e.get("action") == "Quiesce"]
    assert [e["scenario"] for e in ends] == [1, 3]
    # one scenario: plain events, one a line, as docs/design.md §8 has them
    code, out, err = run("schedule", "--lines", write(tmp_path, "one.json", json.dumps(SIMPLE)))
    first = json.loads(out.splitlines()[0])
    assert code == 0 and first["action"] == "Submit" and "scenario" not in first


# --- the scenario's physics ------------------------------------------------------------

@pytest.mark.parametrize("profile", [[[1e-308, 1e-308]], [[1e308, 1e308]], [[0.5, 400]], [[2000, 2e5]]])
def test_profiles_outside_the_physical_range_are_refused(tmp_path, profile):
    doc = dict(SIMPLE, profile=profile)
    code, out, err = run("schedule", write(tmp_path, "p.json", json.dumps(doc)))
    assert code == 2 and "must be between" in err and "profile[0]" in err
    no_traceback(err)


def test_a_moving_module_whose_path_runs_through_another_is_refused(tmp_path):
    moving = dict(mod("m1", "south", (100, 150)), path=[[100, 150], [600, 150]])
    doc = cell([moving, mod("m2", "north", (350, 230))], [])
    code, out, err = run("schedule", write(tmp_path, "m.json", json.dumps(doc)))
    assert code == 2 and "modules[0].path" in err and "'m1'" in err and "'m2'" in err


# --- internal errors ----------------------------------------------------------------------

def boom(scenario):
    raise InternalError("CommitMove is not enabled: the path for m1 does not start where it is")


def crash(scenario):
    return 1 / 0


def test_an_internal_error_is_one_line_and_exit_3():
    out, err = io.StringIO(), io.StringIO()
    assert serve(Input("cell.json", json.dumps(SIMPLE)), boom, out, err) == 3
    assert out.getvalue() == ""
    line = err.getvalue()
    assert line.count("\n") == 1 and line.startswith("tether: cell.json: internal error: InternalError: ")
    assert "CommitMove is not enabled" in line
    out, err = io.StringIO(), io.StringIO()
    assert serve(Input("cell.json", json.dumps(SIMPLE)), crash, out, err) == 3
    assert "ZeroDivisionError" in err.getvalue() and "test_cli.py" in err.getvalue()


def test_an_internal_error_in_json_lines_answers_its_line_and_the_others_run():
    calls = []

    def sometimes(scenario):
        calls.append(scenario)
        if len(calls) == 2:
            boom(scenario)
        return {"ok": len(calls)}

    text = "\n".join([json.dumps(SIMPLE)] * 3) + "\n"
    out, err = io.StringIO(), io.StringIO()
    assert serve(Input("many.jsonl", text), sometimes, out, err) == 3
    answers = [json.loads(ln) for ln in out.getvalue().splitlines()]
    assert answers[0] == {"ok": 1} and answers[2] == {"ok": 3}
    assert answers[1]["error"].startswith("line 2: internal error: InternalError: CommitMove")
    assert err.getvalue().startswith("tether: many.jsonl line 2: internal error")


# --- validate ---------------------------------------------------------------------------------

@pytest.fixture()
def simple(tmp_path):
    code, out, err = run("schedule", "--lines", write(tmp_path, "s.json", json.dumps(SIMPLE)))
    assert code == 0
    return write(tmp_path, "s.json", json.dumps(SIMPLE)), out.splitlines()


def test_a_whole_trace_is_valid(simple, tmp_path):
    sc, lines = simple
    code, out, err = run("validate", "--complete", sc, write(tmp_path, "t.jsonl", "\n".join(lines)))
    assert (code, out) == (0, f"valid: {len(lines)} events\n")


def test_a_trace_with_only_its_submit_is_a_valid_prefix(simple, tmp_path):
    sc, lines = simple
    trace = write(tmp_path, "t.jsonl", lines[0])
    code, out, err = run("validate", sc, trace)
    assert code == 0 and out.startswith("valid prefix: 1 events (no Quiesce yet); still open: r1 (queued)")
    code, out, err = run("validate", "--complete", sc, trace)
    assert code == 1 and "invalid at the end of the trace (after event 1): the trace stops before its Quiesce" in out


def test_a_trace_without_its_quiesce_is_a_prefix(simple, tmp_path):
    sc, lines = simple
    trace = write(tmp_path, "t.jsonl", "\n".join(lines[:-1]))
    code, out, err = run("validate", sc, trace)
    assert code == 0 and out == f"valid prefix: {len(lines) - 1} events (no Quiesce yet); still open: nothing\n"
    assert run("validate", "--complete", sc, trace)[0] == 1


def test_an_empty_trace_is_an_empty_prefix(simple, tmp_path):
    sc, _ = simple
    code, out, err = run("validate", sc, write(tmp_path, "empty.jsonl", ""))
    assert code == 0 and out.startswith("valid prefix: 0 events") and "1 of the scenario's requests not submitted" in out
    assert run("validate", "--complete", sc, write(tmp_path, "empty.jsonl", ""))[0] == 1


def test_a_trace_of_another_scenario_is_refused(simple, tmp_path):
    _, lines = simple
    other = copy.deepcopy(SIMPLE)
    other["requests"][0]["to"] = [500.0, 150.25]
    code, out, err = run("validate", write(tmp_path, "o.json", json.dumps(other)),
                         write(tmp_path, "t.jsonl", "\n".join(lines)))
    assert code == 1 and "invalid at event 1" in out and "the scenario's request 1 is" in out
    extra = copy.deepcopy(SIMPLE)
    extra["requests"] = []
    code, out, err = run("validate", write(tmp_path, "x.json", json.dumps(extra)),
                         write(tmp_path, "t.jsonl", "\n".join(lines)))
    assert code == 0   # a scenario that lists no requests takes any (a daemon's journal)


def test_validate_cannot_read_both_from_standard_input():
    code, out, err = run("validate", "-", "-", stdin=json.dumps(SIMPLE).encode())
    assert code == 2 and "cannot both be standard input" in err


def test_error_messages_name_the_input_once(tmp_path, simple):
    _, lines = simple
    code, out, err = run("validate", write(tmp_path, "bad.json", "{oops"), write(tmp_path, "t.jsonl", lines[0]))
    assert code == 2 and err.startswith("tether: scenario ") and err.count("scenario") == 1, err
    assert "bad.json: not valid JSON" in err


def test_help_reads_as_plain_text():
    code, out, err = run("--help")
    assert code == 0 and "``" not in out and "tether command line" in out


# --- plan ---------------------------------------------------------------------------------------

def plan_of(doc):
    from tether.model.scenario import load_scenario
    from tether.runtime.plan import plan_answer
    return plan_answer(load_scenario(doc))


def test_plan_judges_legality_as_the_scheduler_does():
    def with_request(**r):
        return dict(SIMPLE, requests=[{"process": "p1", "module": "m1", "to": [400.75, 150.25], **r}])
    assert plan_of(with_request(module="m9")) == {"path": None, "reason": "unknown module 'm9'"}
    assert plan_of(with_request(to=[900.0, 150.0]))["reason"] == "destination outside the workspace"
    assert "unknown attribute 'fast'" in plan_of(with_request(attributes=["fast"]))["reason"]
    assert "neither owns it nor has asked for it" in plan_of(with_request(attributes=["release"]))["reason"]


def test_plan_sweeps_moving_modules_as_the_committed_perspective_does():
    moving = dict(mod("m2", "north", (600, 200)), path=[[600, 200], [600, 450]])
    doc = cell([mod("m1", "south", (100, 150)), moving],
               [{"process": "p", "module": "m1", "to": [600, 150], "attributes": ["straight_line"]}])
    assert plan_of(doc) == {"path": None, "reason": "destination occupied by m2"}   # in m2's sweep
    doc["requests"][0]["to"] = [400, 150]
    assert plan_of(doc)["path"] == [[100.0, 150.0], [400.0, 150.0]]
    doc["requests"][0]["module"] = "m2"
    assert plan_of(doc) == {"path": None, "reason": "module 'm2' is moving (it has the rest of a path)"}
