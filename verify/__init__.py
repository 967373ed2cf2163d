"""tether.verify: the verification tooling, apart from what runs the workcell.

The TLC runner (tlc), conformance of the model against TLC's state graphs
(conformance, with the spec-mirroring grid geometry of grid), and TLC's
judgement of the model's own runs (tracecheck). They read spec/ from the
source checkout (:data:`SPEC`) and say so plainly when there is none. The
runtime never imports this package (a test checks it): what moves robots
does not depend on what checks them.
"""

from __future__ import annotations

from pathlib import Path

from tether.model.errors import TetherError

SPEC = Path(__file__).resolve().parent.parent / "spec"


class NoSpecError(TetherError):
    """tether.verify was run without the source checkout's spec/ folder."""


def spec_dir() -> Path:
    """The spec/ folder of the source checkout, or NoSpecError saying where it was looked for."""
    if not (SPEC / "Workcell.tla").is_file():
        raise NoSpecError(f"tether.verify needs the source checkout's spec/ folder (looked for {SPEC}/Workcell.tla); "
                          "run it from a clone of the repository (make spec, make conformance)")
    return SPEC
