"""The tether command line: thin verbs over tether.model.

Every verb reads a scenario document (a file, or standard input) or JSON
lines (one scenario a line, one answer a line), so one process can serve
thousands of cases. Input is read as bytes and must be UTF-8.

Exit status: 0, answered; 1, the answer is a refusal (validate: the trace
breaks a rule) or, in JSON-lines mode, some line could not be answered;
2, the input is unusable (unreadable, not UTF-8, not JSON, not a valid
scenario: one line on stderr naming the field and the value); 3, an
internal error (a bug in tether: one line on stderr naming the input, its
line and the rule that broke). In JSON-lines mode a bad line answers
``{"error": "line N: ..."}`` (an internal error too) and the other lines
still run; the status is the worst line's.

Input is JSON lines when it is not one JSON document as a whole, has more
than one non-blank line, and some line is a whole JSON object starting in
its first column (a pretty-printed document's inner lines are indented;
its first line is a lone ``{``).
"""

from __future__ import annotations

import argparse
import json
import sys
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from tether.model.errors import InternalError, TetherError
from tether.model.scenario import load_scenario
from tether.runtime.plan import plan_answer
from tether.runtime.schedule import schedule_answer
from tether.runtime.validate import TraceError, parse_trace, validate_answer

OK, REFUSED, BAD_INPUT, INTERNAL = 0, 1, 2, 3


class InputError(TetherError):
    """The input cannot be read or is not JSON (exit status 2)."""


@dataclass(frozen=True, slots=True)
class Input:
    name: str      # the file name, or "standard input"
    text: str


def read_input(path: str, stdin=None) -> Input:
    """A file (or '-': standard input) as UTF-8 text, or InputError."""
    name = "standard input" if path == "-" else path
    try:
        if path == "-":
            data = (stdin or sys.stdin.buffer).read()
        else:
            data = Path(path).read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read {name}: {exc.strerror or exc}") from None
    try:
        return Input(name, data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise InputError(f"{name} is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})") from None


def parse_json(text: str) -> object:
    """One JSON value, or InputError saying why not (syntax, nesting, numbers)."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})") from None
    except RecursionError:
        raise InputError("not valid JSON: nested too deeply") from None
    except ValueError as exc:   # e.g. an integer of more digits than Python converts
        raise InputError(f"not valid JSON: {exc}") from None


def json_lines(text: str) -> list[tuple[int, str]] | None:
    """(line number, line) for JSON-lines input; None for one document."""
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip()]
    if len(lines) <= 1:
        return None
    try:
        json.loads(text)
        return None
    except (ValueError, RecursionError):
        pass
    for _, line in lines:
        if line.startswith("{") and line.rstrip().endswith("}"):
            try:
                if isinstance(json.loads(line), dict):
                    return lines
            except (ValueError, RecursionError):
                continue
    return None


def internal(exc: BaseException) -> str:
    """An internal error in one line: what broke, and where."""
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" ({Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
    return f"internal error: {type(exc).__name__}: {exc}{where}"


Answer = Callable[[object], object]   # a scenario -> its JSON answer


def serve(source: Input, answer: Answer, out: TextIO, err: TextIO, per_event: bool = False) -> int:
    """Answer one document, or every line of JSON lines; the exit status."""
    lines = json_lines(source.text)
    if lines is None:
        try:
            result = answer(load_scenario(parse_json(source.text)))
        except InternalError as exc:
            err.write(f"tether: {source.name}: {internal(exc)}\n")
            return INTERNAL
        except TetherError as exc:
            err.write(f"tether: {source.name}: {exc}\n")
            return BAD_INPUT
        except Exception as exc:   # a bug: say so in one line, never a traceback
            err.write(f"tether: {source.name}: {internal(exc)}\n")
            return INTERNAL
        if per_event:
            out.writelines(json.dumps(e) + "\n" for e in result)
        else:
            out.write(json.dumps(result) + "\n")
        return OK
    status = OK
    for number, line in lines:
        try:
            result, code = answer(load_scenario(parse_json(line))), OK
        except InternalError as exc:
            result, code = {"error": f"line {number}: {internal(exc)}"}, INTERNAL
            err.write(f"tether: {source.name} line {number}: {internal(exc)}\n")
        except TetherError as exc:
            result, code = {"error": f"line {number}: {exc}"}, REFUSED
        except Exception as exc:
            result, code = {"error": f"line {number}: {internal(exc)}"}, INTERNAL
            err.write(f"tether: {source.name} line {number}: {internal(exc)}\n")
        status = max(status, code)
        if per_event and code == OK:
            out.writelines(json.dumps({**e, "scenario": number}) + "\n" for e in result)
        elif per_event:
            out.write(json.dumps({"scenario": number, **result}) + "\n")
        else:
            out.write(json.dumps(result) + "\n")
    return status


def validate_verb(scenario_path: str, trace_path: str, complete: bool, out: TextIO, err: TextIO) -> int:
    if scenario_path == "-" and trace_path == "-":
        err.write("tether: the scenario and the trace cannot both be standard input\n")
        return BAD_INPUT
    try:
        source = read_input(scenario_path)
    except InputError as exc:
        err.write(f"tether: scenario: {exc}\n")
        return BAD_INPUT
    try:
        scenario = load_scenario(parse_json(source.text))
    except TetherError as exc:
        err.write(f"tether: scenario {source.name}: {exc}\n")
        return BAD_INPUT
    try:
        trace = read_input(trace_path)
        events = parse_trace(trace.text)
    except (InputError, TraceError) as exc:
        err.write(f"tether: {exc}\n")
        return BAD_INPUT
    try:
        return validate_answer(scenario, events, out, complete=complete)
    except Exception as exc:
        err.write(f"tether: {trace.name}: {internal(exc)}\n")
        return INTERNAL


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tether", description=__doc__.splitlines()[0])
    verbs = parser.add_subparsers(dest="verb", required=True)
    p = verbs.add_parser("plan", help="plan the first request of a scenario (moving modules sweep the rest of their path)")
    p.add_argument("scenario", nargs="?", default="-", help="scenario file or JSON lines ('-' or absent: standard input)")
    p = verbs.add_parser("schedule", help="run a scenario's requests to completion on the simulator; print the trace")
    p.add_argument("scenario", nargs="?", default="-", help="scenario file or JSON lines ('-' or absent: standard input)")
    p.add_argument("--lines", action="store_true",
                   help="one JSON event a line instead of one JSON array; with JSON-lines input every "
                        "event carries \"scenario\": the input line it answers")
    p = verbs.add_parser("validate", help="replay a trace through the model; report the first step that breaks the rules")
    p.add_argument("scenario", help="scenario file ('-': standard input)")
    p.add_argument("trace", help="trace file: JSON lines or a JSON array of events ('-': standard input)")
    p.add_argument("--complete", action="store_true",
                   help="a trace that stops before its Quiesce is an error (exit 1), not a valid prefix")
    args = parser.parse_args(argv)
    if args.verb == "validate":
        return validate_verb(args.scenario, args.trace, args.complete, sys.stdout, sys.stderr)
    try:
        source = read_input(args.scenario)
    except InputError as exc:
        print(f"tether: {exc}", file=sys.stderr)
        return BAD_INPUT
    if args.verb == "plan":
        return serve(source, plan_answer, sys.stdout, sys.stderr)
    return serve(source, schedule_answer, sys.stdout, sys.stderr, per_event=args.lines)


if __name__ == "__main__":
    sys.exit(main())
