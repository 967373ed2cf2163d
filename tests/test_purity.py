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
