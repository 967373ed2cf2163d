"""TLC as the judge of the model's own runs on the spec's grid (issue 5).

The model (scheduler + grid geometry) makes random runs from a
configuration's initial state, choosing among its own enabled actions; each
run's states, mapped by the abstraction function, become a trace. A trace
module then steps TLC through every trace with the spec's ``Next``: a step
that is not a ``Next`` step leaves TLC without a successor, which it
reports as a deadlock (the last state of a trace stutters, so only a broken
step deadlocks). So the model is not its own judge, nor is a dumped graph:
TLC evaluates the spec's actions on the model's states.
"""

from __future__ import annotations

import random
import shutil
import sys
import tempfile
from pathlib import Path

from tether.model.errors import TetherError
from tether.verify import tlc
from tether.verify import spec_dir
from tether.verify.conformance import CONFIGURATIONS, Setting, abstract, concretize, explore, successors



def tla(value: object) -> str:
    """A canonical abstract value as TLA+ text."""
    if isinstance(value, bool):
        return "TRUE" if value else "FALSE"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, frozenset):
        return "{" + ", ".join(sorted(tla(v) for v in value)) + "}"
    if isinstance(value, tuple):
        return "<<" + ", ".join(tla(v) for v in value) + ">>"
    raise TypeError(f"no TLA+ form for {value!r}")


def state_text(canon: tuple) -> str:
    """One abstract state as a TLA+ record of the spec's variables."""
    fields = []
    for name, value in canon:
        if name in ("requestState", "requestAge"):  # functions on request ids: records
            text = "[" + ", ".join(f"{rid} |-> {tla(v)}" for rid, v in value) + "]"
        else:
            text = tla(value)
        fields.append(f"{name} |-> {text}")
    return "[" + ", ".join(fields) + "]"


def initial_model_state(name: str):
    """The configuration's initial state, from a one-state TLC run (its constants and Init)."""
    graph = explore(name, progress=None)
    setting = Setting.of(graph.constants)
    return graph, setting, concretize(graph.states[graph.initial[0]], setting)


def model_runs(setting: Setting, start, runs: int, depth: int, seed: int) -> list[list[tuple]]:
    rng = random.Random(seed)
    traces = []
    for _ in range(runs):
        state, notified = start, frozenset()
        trace = [abstract(state, setting, notified)]
        for _ in range(depth):
            options = successors(state, setting, notified)
            if not options:
                break
            _, state, notified = rng.choice(options)
            trace.append(abstract(state, setting, notified))
        traces.append(trace)
    return traces


def trace_module(name: str, traces: list[list[tuple]]) -> str:
    """The data module for spec/TraceCheck.tla: the configuration's module,
    the checker, and the traces as one constant, TrData."""
    rows = ",\n  ".join("<<" + ", ".join(state_text(s) for s in tr) + ">>" for tr in traces)
    return (f"---- MODULE Trace{name} ----\nEXTENDS {name}, TraceCheck\nTrData == <<\n  {rows}\n>>\n"
            "CheckInit == TraceInit(TrData)\nCheckNext == TraceNext(TrData)\n====\n")


class TraceRejected(TetherError):
    pass


def check_traces(name: str, traces: list[list[tuple]]) -> tlc.TLCResult:
    """Have TLC step through the traces with the spec's Next; raise if a step is not a Next step."""
    spec = spec_dir()
    cfg = (spec / f"{name}.cfg").read_text()
    keep = [ln for ln in cfg.splitlines()
            if not ln.startswith(("INVARIANT", "PROPERTY", "SPECIFICATION", "INIT", "NEXT"))]
    work = Path(tempfile.mkdtemp(prefix="tether-trace-"))
    try:
        for f in spec.glob("*.tla"):
            shutil.copy(f, work / f.name)
        (work / f"Trace{name}.tla").write_text(trace_module(name, traces))
        (work / f"Trace{name}.cfg").write_text("\n".join(keep) + "\nINIT CheckInit\nNEXT CheckNext\n")
        result = tlc.run_tlc(work / f"Trace{name}.tla", work / f"Trace{name}.cfg", workers=1, progress=None)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    if result.result != "ok":
        where = [ln for ln in result.output.splitlines() if ln.startswith(("/\\ t =", "/\\ i ="))][-2:]
        raise TraceRejected(f"TLC refused a trace ({result.result}): {' '.join(where)}")
    return result


def main(argv: list[str] | None = None) -> int:
    args = list(argv or sys.argv[1:])
    names = args or list(CONFIGURATIONS)
    for name in names:
        _, setting, start = initial_model_state(name)
        traces = model_runs(setting, start, runs=100, depth=30, seed=1)
        steps = sum(len(t) - 1 for t in traces)
        result = check_traces(name, traces)
        print(f"{name}: TLC accepted {len(traces)} model traces, {steps} steps "
              f"({result.distinct_states} distinct trace states, {result.seconds:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
