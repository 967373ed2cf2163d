"""Benchmark the closed-form kinematics the planner and the simulator call most.

Prints microseconds per call and the same figure as a multiple of two
baselines timed in this process (an empty Python function call and
math.sqrt), so numbers from different machines can be compared; writes the
table to bench/results/kinematics.txt. Never part of the test pass/fail.

Run: .venv/bin/python bench/kinematics.py
"""

from __future__ import annotations

import math
import platform
import sys
import timeit
from pathlib import Path

from tether.model import kinematics as kin
from tether.model.kinematics import Profile

RESULTS = Path(__file__).resolve().parent / "results" / "kinematics.txt"
PROFILE = Profile.from_pairs([[2000, 400], [1000, 800]])
PATH = [(200.0, 300.0), (200.0, 120.0), (900.0, 120.0), (900.0, 450.0)]  # retract, across, extend


def _empty() -> None:
    """Baseline: the cost of calling a Python function at all."""


def per_call_us(stmt, repeat: int = 7) -> float:
    """Best-of-`repeat` microseconds per call; the minimum is the least noisy estimate."""
    timer = timeit.Timer(stmt)
    number, _ = timer.autorange()
    return min(timer.repeat(repeat=repeat, number=number)) / number * 1e6


def measure() -> list[tuple[str, float]]:
    half = kin.path_time(PROFILE, PATH) / 2
    x = 2.0
    return [
        ("baseline: empty function call", per_call_us(lambda: _empty())),
        ("baseline: math.sqrt", per_call_us(lambda: math.sqrt(x))),
        ("segment_time (cruising, 700 mm)", per_call_us(lambda: PROFILE.segment_time(700.0))),
        ("segment_time (turns back, 100 mm)", per_call_us(lambda: PROFILE.segment_time(100.0))),
        ("distance_at (700 mm, mid-motion)", per_call_us(lambda: PROFILE.distance_at(700.0, 0.7))),
        ("position_at (3 segments, halfway)", per_call_us(lambda: kin.position_at(PROFILE, PATH, half))),
        ("path_time (3 segments)", per_call_us(lambda: kin.path_time(PROFILE, PATH))),
        ("remaining_path (3 segments, halfway)", per_call_us(lambda: kin.remaining_path(PROFILE, PATH, half))),
    ]


def table(rows: list[tuple[str, float]]) -> str:
    empty, sqrt = rows[0][1], rows[1][1]
    lines = [
        f"tether kinematics benchmark - Python {platform.python_version()} on {platform.machine()} ({sys.platform})",
        "profile [[2000, 400], [1000, 800]]; lambda-call overhead included in every row, baselines too",
        "",
        f"{'operation':<40} {'us/call':>9} {'x empty call':>13} {'x math.sqrt':>12}",
        f"{'-' * 40} {'-' * 9} {'-' * 13} {'-' * 12}",
    ]
    lines += [f"{name:<40} {us:>9.3f} {us / empty:>13.1f} {us / sqrt:>12.1f}" for name, us in rows]
    return "\n".join(lines) + "\n"


def main() -> None:
    text = table(measure())
    print(text, end="")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(text)
    print(f"written to {RESULTS}")


if __name__ == "__main__":
    main()
