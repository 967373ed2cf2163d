"""Run every lemma and every wrong twin; exit 1 if a lemma fails or a twin survives.

``make proofs`` runs this. One line per lemma (``PROVED ...``) and per twin
(``REFUTED ... (as expected): <counterexample>``), then a summary with the
total time. A lemma without a wrong twin is a defect too (a proof that
cannot fail proves nothing), so it fails the run; so does a twin that
does not keep its lemma's premises without saying what it changes.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

if __package__ in (None, ""):  # pragma: no cover - run as a script
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from proofs import cspace, envelope, frames, kinematics, retraction, start_safety, sweep, three_segment
from proofs.common import run_check, unstated_changes

MODULES = (cspace, frames, envelope, retraction, sweep, three_segment, kinematics, start_safety)


def main() -> int:
    t0 = time.perf_counter()
    lemmas: set[str] = set()
    twinned: set[str] = set()
    bad = proved = refuted = 0
    checks = [check for mod in MODULES for check in mod.checks()]
    for check in checks:
        r = run_check(check)
        print(r.line(), flush=True)
        if check.is_twin:
            twinned.add(check.twin_of)
            refuted += r.ok
        else:
            lemmas.add(check.name)
            proved += r.ok
        bad += not r.ok
    for twin in unstated_changes(checks):
        print(f"FAILED {twin.name}: it does not keep the premises of {twin.twin_of}; keep them, or say "
              "what it changes (Check.changes)")
        bad += 1
    for name in sorted(lemmas - twinned):
        print(f"FAILED {name}: no wrong twin (nothing shows this proof can fail)")
        bad += 1
    for name in sorted(twinned - lemmas):
        print(f"FAILED {name}: a wrong twin names a lemma that does not exist")
        bad += 1
    dt = time.perf_counter() - t0
    print(f"{proved} lemma checks proved, {refuted} wrong twins refuted, {bad} failures; total {dt:.2f}s")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
