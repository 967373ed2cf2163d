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

from tether.model.engine import REALTIME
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


# --- the daemon and its clients ----------------------------------------------------

def run_verb(args, out: TextIO, err: TextIO) -> int:
    from tether.runtime.cells import demo_world
    from tether.runtime.daemon.journal import JournalError
    from tether.runtime.daemon.main import run
    world = None
    if args.scenario is not None:
        try:
            source = read_input(args.scenario)
            world = parse_json(source.text)
            load_scenario(world)
        except TetherError as exc:
            err.write(f"tether: {exc}\n")
            return BAD_INPUT
    elif not (Path(args.data) / "journal.sqlite").exists():
        world = demo_world()
    from tether.runtime.drivers.controller import ControllerError
    controller = Path(args.controller) if args.controller else None
    try:
        return run(Path(args.data), world, args.host, args.port, args.lease, args.durable,
                   controller=controller, use_uvloop=args.uvloop, out=out)
    except (JournalError, ControllerError, OSError) as exc:
        err.write(f"tether: {exc}\n")
        return BAD_INPUT


DEFAULT_SIM_SOCKET = ".tether/sim.sock"


def _fault(text: str) -> tuple[str, str, tuple[float, float]]:
    from tether.runtime.drivers.simulated import SimulatedController
    parts = text.split(":")
    if len(parts) not in (2, 3) or parts[1] not in SimulatedController.FAULTS:
        raise argparse.ArgumentTypeError(f"expected MODULE:drift:VX,VY or MODULE:stall, got {text!r}")
    rate = _point(parts[2]) if len(parts) == 3 else (0.0, 0.0)
    return parts[0], parts[1], rate


def sim_verb(args, out: TextIO, err: TextIO) -> int:
    """`tether sim`: serve the simulator, or (--inject, --look) talk to a running one."""
    from tether.runtime.cells import demo_world
    from tether.runtime.drivers.controller import ControllerError
    from tether.runtime.drivers.remote import ask
    socket_path = Path(args.socket)
    if args.inject or args.look:
        try:
            for module, kind, rate in args.inject or ():
                ask(socket_path, "fault", module=module, kind=kind, rate=list(rate))
                out.write(f"tether sim: {kind} injected into {module}\n")
            if args.look:
                out.write(json.dumps(ask(socket_path, "look")) + "\n")
        except ControllerError as exc:
            err.write(f"tether sim: {exc}\n")
            return REFUSED
        return OK
    if args.scenario is not None:
        try:
            world = parse_json(read_input(args.scenario).text)
            scenario = load_scenario(world)
        except TetherError as exc:
            err.write(f"tether sim: {exc}\n")
            return BAD_INPUT
    else:
        scenario = load_scenario(demo_world())
    from tether.runtime.daemon.main import run_simulator
    try:
        socket_path.parent.mkdir(parents=True, exist_ok=True)
        return run_simulator(socket_path, {m.id: m.at for m in scenario.modules}, out=out)
    except OSError as exc:
        err.write(f"tether sim: cannot serve on {socket_path}: {exc}\n")
        return BAD_INPUT


def _session_file() -> Path:
    return Path.home() / ".cache" / "tether" / "sessions.json"


def _client(url: str):
    """A session for this command line, kept between calls (an hour's lease)."""
    from tether.client import ApiError, Client
    path = _session_file()
    try:
        known = json.loads(path.read_text())
    except (OSError, ValueError):
        known = {}
    saved = known.get(url)
    if saved:
        c = Client(url, session=(saved["id"], saved["token"]))
        try:
            c.moves()
            return c
        except ApiError:
            c.http.close()
    c = Client(url, lease=3600.0)
    known[url] = {"id": c.id, "token": c.token}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(known))
        path.chmod(0o600)
    except OSError:
        pass
    return c


def _point(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y (two numbers), got {text!r}") from None
    return (x, y)


def _show_move(m) -> str:
    text = f"{m.id}: {m.module} to [{m.to[0]:g}, {m.to[1]:g}] {m.status}"
    if m.reason:
        text += f" ({m.reason})"
    elif m.waiting_for and m.status == "queued":
        text += f" (waiting: {m.waiting_for})"
    return text


def client_verb(args, out: TextIO, err: TextIO) -> int:
    from tether.client import ApiError, ClientError, NoDaemon, state
    try:
        if args.verb == "status":
            st = state(args.url)
            out.write(f"{'module':<8} {'state':<10} {'owner':<14} {'position':<22} queue\n")
            for m in st.modules:
                pos = f"[{m.at[0]:.1f}, {m.at[1]:.1f}]"
                out.write(f"{m.id:<8} {m.state:<10} {m.owner or '-':<14} {pos:<22} {len(m.queue)}\n")
            if st.incident:
                out.write(f"INCIDENT at t={st.incident['t']:.3f}: {st.incident['reason']}\n")
            return OK
        client = _client(args.url)
        if args.verb == "move":
            attrs = [a for a, on in (("notify", args.notify), ("acquire", args.acquire), ("release", args.release),
                                     ("immediate", args.immediate), ("straight_line", args.straight),
                                     ("non_disturbing", args.non_disturbing)) if on]
            m = client.move(args.module, args.to, attrs)
            if args.wait and not m.final:
                live = out.isatty()
                shown = [None]

                def progress(m):   # one line, redrawn on a terminal; a line per change otherwise
                    line = _show_move(m)
                    if live:
                        out.write("\r" + line.ljust(78))
                    elif line != shown[0]:
                        out.write(line + "\n")
                    shown[0] = line
                    out.flush()
                m = client.wait(m.id, timeout=args.timeout, progress=progress)
                if live:
                    out.write("\r")
                elif _show_move(m) == shown[0]:
                    return OK if m.status != "rejected" else REFUSED
            out.write(_show_move(m) + "\n")
            return OK if m.status != "rejected" else REFUSED
        if args.verb == "cancel":
            out.write(_show_move(client.cancel(args.move)) + "\n")
            return OK
        if args.verb == "watch":
            import asyncio

            from tether.client import AsyncClient

            async def follow() -> None:
                async with await AsyncClient.open(args.url) as c:
                    async for ev in c.events(since=args.since):
                        out.write(json.dumps(ev) + "\n")
                        out.flush()
            try:
                asyncio.run(follow())
            except KeyboardInterrupt:
                pass
            return OK
    except NoDaemon as exc:
        err.write(f"tether: {exc}; start one with `make run` or `tether run`\n")
        return BAD_INPUT
    except ApiError as exc:
        err.write(f"tether: refused: {exc}\n")
        return REFUSED
    except ClientError as exc:
        err.write(f"tether: {exc}\n")
        return REFUSED
    return BAD_INPUT


def trace_verb(args, out: TextIO, err: TextIO) -> int:
    from tether.runtime.daemon.journal import Journal, JournalError
    path = Path(args.data) / Journal.FILE
    if not path.exists():
        err.write(f"tether: no journal at {path}\n")
        return BAD_INPUT
    try:
        journal = Journal(args.data)
    except JournalError as exc:
        err.write(f"tether: {exc}\n")
        return BAD_INPUT
    try:
        if args.world:
            out.write(journal.meta("world") + "\n")
        else:
            for _, ev in journal.events():
                out.write(json.dumps(ev) + "\n")
    finally:
        journal.close()
    return OK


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
    p.add_argument("--realtime", action="store_true",
                   help="decide as the daemon does (searches answered between cycles, a bounded cycle) "
                        "instead of everything that can be decided at once")
    p = verbs.add_parser("validate", help="replay a trace through the model; report the first step that breaks the rules")
    p.add_argument("scenario", help="scenario file ('-': standard input)")
    p.add_argument("trace", help="trace file: JSON lines or a JSON array of events ('-': standard input)")
    p.add_argument("--complete", action="store_true",
                   help="a trace that stops before its Quiesce is an error (exit 1), not a valid prefix")
    p = verbs.add_parser("run", help="start the daemon on the simulated workcell (the demo cell unless --scenario)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default: loopback only)")
    p.add_argument("--port", type=int, default=8765)
    p.add_argument("--data", default=".tether", help="the journal's folder (default .tether); resumed if it exists")
    p.add_argument("--scenario", help="the world to start from (its requests are not submitted)")
    p.add_argument("--lease", type=float, default=30.0, help="s a session lives without a call (default 30)")
    p.add_argument("--durable", action="store_true",
                   help="synchronous=FULL, commits grouped on a writer thread: they survive a power loss too")
    p.add_argument("--controller", metavar="SOCKET",
                   help=f"drive a running `tether sim` at this socket (e.g. {DEFAULT_SIM_SOCKET}) instead of the "
                        "simulator in this process")
    p.add_argument("--uvloop", action="store_true", help="run on uvloop instead of the stock asyncio loop")
    p = verbs.add_parser("sim", help="the kinematic simulator as its own process, on a local socket")
    p.add_argument("--socket", default=DEFAULT_SIM_SOCKET, help=f"the Unix socket (default {DEFAULT_SIM_SOCKET})")
    p.add_argument("--scenario", help="the world whose modules it simulates (default the demo cell)")
    p.add_argument("--inject", type=_fault, action="append", metavar="MODULE:KIND[:VX,VY]",
                   help="inject a fault into a running simulator: drift (at VX,VY mm/s) or stall")
    p.add_argument("--look", action="store_true", help="print a running simulator's positions")
    url = dict(default="http://127.0.0.1:8765", help="the daemon (default the local one)")
    p = verbs.add_parser("move", help="ask a running daemon to move a module")
    p.add_argument("module")
    p.add_argument("to", type=_point, help="X,Y in mm")
    p.add_argument("--url", **url)
    for flag in ("notify", "immediate", "straight", "non-disturbing", "wait"):
        p.add_argument(f"--{flag}", action="store_true")
    own = p.add_mutually_exclusive_group()
    own.add_argument("--acquire", action="store_true")
    own.add_argument("--release", action="store_true")
    p.add_argument("--timeout", type=float, default=120.0, help="s --wait waits (default 120)")
    p = verbs.add_parser("status", help="the modules of a running daemon: state, owner, position, queue")
    p.add_argument("--url", **url)
    p = verbs.add_parser("watch", help="follow a running daemon's events")
    p.add_argument("--url", **url)
    p.add_argument("--since", type=int, default=None, help="replay what followed event N first")
    p = verbs.add_parser("cancel", help="withdraw a move not yet committed")
    p.add_argument("move")
    p.add_argument("--url", **url)
    p = verbs.add_parser("trace", help="the trace recorded in a daemon's journal, one event a line")
    p.add_argument("--data", default=".tether")
    p.add_argument("--world", action="store_true", help="print the world the daemon started from instead")
    args = parser.parse_args(argv)
    if args.verb == "run":
        return run_verb(args, sys.stdout, sys.stderr)
    if args.verb == "sim":
        return sim_verb(args, sys.stdout, sys.stderr)
    if args.verb in ("move", "status", "watch", "cancel"):
        return client_verb(args, sys.stdout, sys.stderr)
    if args.verb == "trace":
        return trace_verb(args, sys.stdout, sys.stderr)
    if args.verb == "validate":
        return validate_verb(args.scenario, args.trace, args.complete, sys.stdout, sys.stderr)
    try:
        source = read_input(args.scenario)
    except InputError as exc:
        print(f"tether: {exc}", file=sys.stderr)
        return BAD_INPUT
    if args.verb == "plan":
        return serve(source, plan_answer, sys.stdout, sys.stderr)
    answer = (lambda sc: schedule_answer(sc, REALTIME)) if args.realtime else schedule_answer
    return serve(source, answer, sys.stdout, sys.stderr, per_event=args.lines)


if __name__ == "__main__":
    sys.exit(main())
