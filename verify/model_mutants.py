"""Model mutation coverage: every rule of the model is killed by some check.

Theory of operation. ``verify/model_mutants.json`` lists mutants of the
pure model (and of the daemon's parts that decide or check: the policy's
budget, the monitor), each one exact text of one file replaced by another
(a guard removed, a rule weakened, an answer kept for the wrong world). For
each mutant the project is copied (sources, tests, spec; no virtual
environment, no git), the text replaced (it must occur exactly once, so a
mutant never silently stops applying when the code changes), and the
mutant's checks are run on the copy in order until one fails: that check
*kills* it. A check is a pytest target of ``make test`` (a file or a test)
or ``conformance`` (``make conformance``'s model-against-TLC check). The
copy is imported as ``tether`` ahead of the editable install (PYTHONPATH;
the runner makes sure of it before it trusts a verdict), and the checks'
own subprocesses (the daemon, the CLI) inherit it. Hypothesis runs
derandomized (tests/conftest.py), so a mutant's killer is the same on
every run.

The record (``killed_by``, written by ``--record``) is compared on every
run: a mutant that survives, or dies by another check than recorded, is a
failure (a mutant may be held ``equivalent``, with the reason: then it
must survive, and its killing would be the failure), so the kill table in the repository is the one the current code
and tests give. A check that runs past its time limit counts as a kill
(``make test`` would hang) and is recorded as such.

    python -m tether.verify.model_mutants verify/model_mutants.json [--only NAME] [--record]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COPIED = ("model", "runtime", "client", "verify", "tests", "bench", "spec", "proofs")
LIMIT = 900.0   # s per check


@dataclass(frozen=True, slots=True)
class Kill:
    mutant: str
    killed_by: str | None     # the check, "<check> (timed out)", or None: it survived
    seconds: float


class MutantError(Exception):
    pass


def apply(text: str, find: str, replace_by: str, name: str, path: str) -> str:
    count = text.count(find)
    if count != 1:
        raise MutantError(f"mutant {name}: its text occurs {count} times in {path} (it must occur exactly once)")
    return text.replace(find, replace_by)


def _copy(dest: Path) -> Path:
    """The project, copied for one mutant; returns the folder that holds ``tether``."""
    tree = dest / "tether"
    tree.mkdir()
    for name in COPIED:
        if (ROOT / name).exists():
            shutil.copytree(ROOT / name, tree / name,
                            ignore=shutil.ignore_patterns("__pycache__", ".hypothesis", "results", "*.pyc"))
    for f in ROOT.iterdir():
        if f.is_file() and f.suffix in (".py", ".toml", ".cfg", ".ini", ".txt", ".md"):
            shutil.copy(f, tree / f.name)
    return dest


def _env(pkg: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(pkg) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.setdefault("TETHER_CRASH_POINTS", "2")
    env["TETHER_HYPOTHESIS_PROFILE"] = "derandomize"   # the same examples every run: the same killer (tests/conftest.py)
    return env


def _command(check: str) -> list[str]:
    if check == "conformance":
        return [sys.executable, "-m", "tether.verify.conformance", "--fail-fast"]
    return [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", check]


def hunt(mutant: dict) -> Kill:
    began = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="tether-model-mutant-") as tmp:
        pkg = _copy(Path(tmp))
        tree = pkg / "tether"
        target = tree / mutant["file"]
        target.write_text(apply(target.read_text(encoding="utf-8"), mutant["find"], mutant["replace"],
                                mutant["name"], mutant["file"]), encoding="utf-8")
        env = _env(pkg)
        where = subprocess.run([sys.executable, "-c", "import tether.model; print(tether.model.__file__)"],
                               cwd=tree, env=env, capture_output=True, text=True)
        if not where.stdout.strip().startswith(str(tree)):
            raise MutantError(f"the copy is not what imports as tether: {where.stdout.strip()} {where.stderr.strip()}")
        for check in mutant["checks"]:
            try:
                out = subprocess.run(_command(check), cwd=tree, env=env, capture_output=True, text=True,
                                     timeout=LIMIT)
            except subprocess.TimeoutExpired:
                return Kill(mutant["name"], f"{check} (timed out)", time.monotonic() - began)
            if out.returncode != 0:
                return Kill(mutant["name"], check, time.monotonic() - began)
    return Kill(mutant["name"], None, time.monotonic() - began)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("mutants", type=Path)
    ap.add_argument("--only", action="append", default=[], help="run only this mutant (repeatable)")
    ap.add_argument("--record", action="store_true", help="write each mutant's killer into the file")
    args = ap.parse_args(argv)
    doc = json.loads(args.mutants.read_text(encoding="utf-8"))
    chosen = [m for m in doc["mutants"] if not args.only or m["name"] in args.only]
    failures = 0
    kills: dict[str, str | None] = {}
    for m in chosen:
        try:
            kill = hunt(m)
        except MutantError as exc:
            print(f"{m['name']}: {exc}", flush=True)
            failures += 1
            continue
        recorded = m.get("killed_by")
        verdict = ("SURVIVED" if kill.killed_by is None else f"killed by {kill.killed_by}")
        if kill.killed_by is None and m.get("equivalent"):
            verdict += " (held equivalent: see its note)"
        same = args.record or recorded == kill.killed_by
        print(f"{m['name']:<40} {verdict:<60} {kill.seconds:6.0f} s"
              + ("" if same else f"   (recorded: {recorded})"), flush=True)
        kills[m["name"]] = kill.killed_by
        if (kill.killed_by is None) != bool(m.get("equivalent")) or not same:
            failures += 1   # a survivor, or a mutant held equivalent that some check kills after all
        if args.record:
            m["killed_by"] = kill.killed_by
    if args.record:
        args.mutants.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    survivors = sum(1 for k in kills.values() if k is None)
    print(f"{len(kills)} mutants run, {len(kills) - survivors} killed, {survivors} survived", flush=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
