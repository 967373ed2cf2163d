"""The model's mutant list stays true: every mutant still applies and has its killer.

``make model-mutants`` (verify/model_mutants.py) runs each mutant of
verify/model_mutants.json against its checks, which takes tens of
minutes; here, on every ``make test``, the cheap half: each mutant's text
occurs exactly once in its file (a refactoring that moves it makes this
fail, rather than the mutant silently stop applying), its checks exist, and
the recorded killer is one of them.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tether.verify.model_mutants import apply

ROOT = Path(__file__).resolve().parents[1]
DOC = json.loads((ROOT / "verify" / "model_mutants.json").read_text(encoding="utf-8"))


@pytest.mark.parametrize("mutant", DOC["mutants"], ids=lambda m: m["name"])
def test_the_mutant_applies_and_has_a_recorded_killer(mutant):
    text = (ROOT / mutant["file"]).read_text(encoding="utf-8")
    assert apply(text, mutant["find"], mutant["replace"], mutant["name"], mutant["file"]) != text
    for check in mutant["checks"]:
        assert check == "conformance" or (ROOT / check.split("::")[0]).exists(), check
    killer = mutant["killed_by"]
    if mutant.get("equivalent"):   # held to change nothing a user could see; it must say why
        assert killer is None and len(mutant["equivalent"]) > 40
        return
    assert killer is not None, f"{mutant['name']} survives every check: {mutant['why']}"
    assert killer.removesuffix(" (timed out)") in mutant["checks"], killer


def test_the_names_are_unique():
    names = [m["name"] for m in DOC["mutants"]]
    assert len(names) == len(set(names))
