"""The ``tether`` command line: thin verbs over tether.model.

Every verb reads a scenario document (a file, or standard input) or JSON
lines (one scenario a line, one answer a line), so one process can serve
thousands of cases. A bad document is a clear message on stderr and exit
status 2; in JSON-lines mode a bad line answers ``{"error": ...}`` on its
own line, the other lines still run, and the exit status is 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Iterator
from typing import TextIO

from tether.model.errors import TetherError
from tether.model.scenario import load_scenario
from tether.runtime.plan import plan_answer
from tether.runtime.schedule import schedule_answer
from tether.runtime.validate import validate_answer


def _documents(text: str) -> Iterator[tuple[int, str]] | None:
    """JSON lines -> (line number, line); None when the text is one document."""
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip()]
    if len(lines) <= 1:
        return None
    try:
        json.loads(lines[0][1])
    except json.JSONDecodeError:
        return None  # a pretty-printed single document
    return iter(lines)


def _trace_lines(scenario) -> str:
    return "\n".join(json.dumps(e) for e in schedule_answer(scenario))


def serve(text: str, answer: Callable, out: TextIO, err: TextIO, raw: bool = False) -> int:
    lines = _documents(text)
    if lines is None:
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            err.write(f"tether: input is not valid JSON: {exc}\n")
            return 2
        try:
            result = answer(load_scenario(doc))
        except TetherError as exc:
            err.write(f"tether: {exc}\n")
            return 2
        out.write((result if raw else json.dumps(result)) + "\n")
        return 0
    status = 0
    dumps, loads = json.dumps, json.loads
    for number, line in lines:
        try:
            result = answer(load_scenario(loads(line)))
        except json.JSONDecodeError as exc:
            result, status = {"error": f"line {number}: not valid JSON: {exc}"}, 1
        except TetherError as exc:
            result, status = {"error": f"line {number}: {exc}"}, 1
        out.write(dumps(result) + "\n")
    return status


def _read(path: str) -> str:
    if path == "-":
        return sys.stdin.read()
    with open(path, encoding="utf-8") as fh:
        return fh.read()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tether", description=__doc__.splitlines()[0])
    verbs = parser.add_subparsers(dest="verb", required=True)
    p = verbs.add_parser("plan", help="plan the first request of a scenario (moving modules sweep the rest of their path)")
    p.add_argument("scenario", nargs="?", default="-", help="scenario file or JSON lines ('-' or absent: standard input)")
    p = verbs.add_parser("schedule", help="run a scenario's requests to completion on the simulator; print the trace")
    p.add_argument("scenario", nargs="?", default="-", help="scenario file or JSON lines ('-' or absent: standard input)")
    p.add_argument("--lines", action="store_true", help="one JSON event per line (for a single scenario) instead of an array")
    p = verbs.add_parser("validate", help="replay a trace through the model; report the first step that breaks the rules")
    p.add_argument("scenario", help="scenario file ('-': standard input)")
    p.add_argument("trace", help="trace file: JSON lines or a JSON array of events ('-': standard input)")
    args = parser.parse_args(argv)
    try:
        text = _read(args.scenario)
    except OSError as exc:
        print(f"tether: cannot read {args.scenario}: {exc.strerror}", file=sys.stderr)
        return 2
    if args.verb == "plan":
        return serve(text, plan_answer, sys.stdout, sys.stderr)
    if args.verb == "schedule":
        if args.lines:
            return serve(text, _trace_lines, sys.stdout, sys.stderr, raw=True)
        return serve(text, schedule_answer, sys.stdout, sys.stderr)
    if args.verb == "validate":
        try:
            trace = _read(args.trace)
        except OSError as exc:
            print(f"tether: cannot read {args.trace}: {exc.strerror}", file=sys.stderr)
            return 2
        return validate_answer(text, trace, sys.stdout, sys.stderr)
    return 2  # argparse refuses unknown verbs before this


if __name__ == "__main__":
    sys.exit(main())
