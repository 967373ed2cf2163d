"""model/ is the pure core: no clock, no I/O, no threads, nothing from runtime/."""

from __future__ import annotations

import ast
import pathlib

import pytest

MODEL = pathlib.Path(__file__).resolve().parent.parent / "model"
ALLOWED = {"__future__", "math", "bisect", "heapq", "dataclasses", "enum", "typing", "collections",
           "collections.abc", "numbers", "json", "itertools", "functools"}


@pytest.mark.parametrize("path", sorted(MODEL.glob("*.py")), ids=lambda p: p.name)
def test_model_imports_only_pure_modules(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [node.module or ""]
        else:
            continue
        for name in names:
            assert name in ALLOWED or name.startswith("tether.model"), f"{path.name} imports {name}"


RUNTIME = pathlib.Path(__file__).resolve().parent.parent / "runtime"


def _imports(path: pathlib.Path) -> list[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            out.append(node.module or "")
    return out


@pytest.mark.parametrize("path", sorted(RUNTIME.rglob("*.py")), ids=lambda p: str(p.relative_to(RUNTIME)))
def test_the_runtime_never_imports_the_verification_tooling_or_the_benchmarks(path):
    for name in _imports(path):
        assert not name.startswith(("tether.verify", "bench", "tests")), f"{path.name} imports {name}"


def test_the_safety_monitor_shares_nothing_with_the_geometry_kernel():
    """runtime/monitor.py computes shadows itself: of the model it may use
    only the kinematics (where a module is at a time) and the one tolerance."""
    names = [n for n in _imports(RUNTIME / "monitor.py") if n.startswith("tether")]
    assert set(names) <= {"tether.model.kinematics", "tether.model.tolerance"}, names


CLIENT = pathlib.Path(__file__).resolve().parent.parent / "client"


@pytest.mark.parametrize("path", sorted(CLIENT.rglob("*.py")), ids=lambda p: p.name)
def test_the_client_does_not_import_the_model(path):
    for name in _imports(path):
        assert not name.startswith(("tether.model", "tether.runtime", "tether.verify")), f"{path.name} imports {name}"
