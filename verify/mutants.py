"""Spec mutation coverage: every guard of Next is killed by some configuration.

Theory of operation. ``spec/mutants.json`` lists mutants of
``spec/Workcell.tla``, each one exact text replaced by another (a guard
removed, a rule weakened). For each mutant the spec folder is copied, the
text replaced (it must occur exactly once, so a mutant never silently stops
applying when the spec changes), and the configurations of
``spec/models.json`` are run on the copy, fastest first, until one gives
another verdict than its record: that configuration *kills* the mutant. A
mutant no configuration kills is a rule no check exercises.

The record (``killed_by``, ``verdict``, written by ``--record``) is
compared on every run: a mutant that survives, or dies by another
configuration or verdict than recorded, is a failure, so the kill table in
the repository is always the one the current spec and configurations give.

    python -m tether.verify.mutants spec/mutants.json [--only NAME] [--record]
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from tether.verify.tlc import Model, TLCError, load_models, run_model

SPEC = "Workcell.tla"


@dataclass(frozen=True, slots=True)
class Kill:
    mutant: str
    killed_by: str | None     # the configuration, or None: it survived
    verdict: str | None       # what that configuration gave instead of its record
    tried: int                # configurations run


def apply(text: str, find: str, replace_by: str, name: str) -> str:
    count = text.count(find)
    if count != 1:
        raise TLCError(f"mutant {name}: its text occurs {count} times in {SPEC} (it must occur exactly once)")
    return text.replace(find, replace_by)


def hunt(spec_dir: Path, mutant: dict, models: Sequence[Model]) -> Kill:
    """Run the configurations on the mutated spec until one changes its verdict."""
    with tempfile.TemporaryDirectory(prefix="tether-mutant-") as tmp:
        here = Path(tmp)
        for f in spec_dir.iterdir():
            if f.suffix in (".tla", ".cfg"):
                shutil.copy(f, here / f.name)
        text = (spec_dir / SPEC).read_text(encoding="utf-8")
        (here / SPEC).write_text(apply(text, mutant["find"], mutant["replace"], mutant["name"]), encoding="utf-8")
        for tried, model in enumerate(models, start=1):
            moved = replace(model, module=here / model.module.name, cfg=here / model.cfg.name)
            got = run_model(moved, progress=None)
            if got.result.startswith("error"):   # TLC failed to answer: that is no check catching the mutant
                raise TLCError(f"mutant {mutant['name']}: {model.name} gave no verdict ({got.result})")
            if got.result != model.expected:
                return Kill(mutant["name"], model.name, got.result, tried)
        return Kill(mutant["name"], None, None, len(models))


def cost_order(model: Model) -> tuple[bool, int, str]:
    """The order configurations are tried in: the checks proper before the
    Debug witnesses (expected to fail, showing that something is
    reachable), the smallest state graphs first. Deterministic, so the
    configuration recorded as the killer does not move with timings."""
    return (model.expected.startswith("Debug"), model.distinct_states or 0, model.name)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tether.verify.mutants", description=__doc__.splitlines()[0])
    parser.add_argument("mutants", type=Path, help="path of spec/mutants.json")
    parser.add_argument("--models", type=Path, default=None, help="models.json (default: beside the mutants)")
    parser.add_argument("--only", action="append", metavar="NAME", help="this mutant only (repeatable)")
    parser.add_argument("--record", action="store_true", help="write killed_by and verdict into the mutants file")
    ns = parser.parse_args(argv)
    doc = json.loads(ns.mutants.read_text(encoding="utf-8"))
    models_path = ns.models or ns.mutants.parent / "models.json"
    try:
        models = sorted((m for m in load_models(models_path) if m.hunt), key=cost_order)
        chosen = [m for m in doc["mutants"] if not ns.only or m["name"] in ns.only]
        rows = [("mutant", "killed by", "verdict", "tried", "")]
        failed = False
        for mutant in chosen:
            print(f"== {mutant['name']}: {mutant['description']}", file=sys.stderr, flush=True)
            try:
                kill = hunt(models_path.parent, mutant, models)
            except TLCError as exc:   # this mutant no longer applies: say so, go on with the others
                failed = True
                rows.append((mutant["name"], "-", "-", "0", f"ERROR: {exc}"))
                continue
            problem = ""
            if kill.killed_by is None:
                problem = "SURVIVED: no configuration catches it"
            elif not ns.record and (mutant.get("killed_by"), mutant.get("verdict")) != (kill.killed_by, kill.verdict):
                problem = f"recorded: {mutant.get('killed_by')} ({mutant.get('verdict')})"
            failed = failed or bool(problem)
            if ns.record:   # a survivor is recorded as one: a hole in the checks, listed until closed
                mutant["killed_by"], mutant["verdict"] = kill.killed_by, kill.verdict
                ns.mutants.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")   # kept as it goes
            rows.append((kill.mutant, kill.killed_by or "-", kill.verdict or "-", str(kill.tried),
                         problem or ("recorded" if ns.record else "as recorded")))
    except TLCError as exc:
        print(f"mutants: {exc}", file=sys.stderr)
        return 2
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    print("\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
