"""The built-in demo cell: what `tether run` drives when no scenario is given.

Eight modules on a 1200 x 900 mm platen, two on each cable edge, facing
into the cell; the profile of a typical Sawyer-motor module. The demo of
the reference model (bench/demo.py) runs its workload on the same cell.
"""

from __future__ import annotations

WIDTH, HEIGHT = 1200.0, 900.0
PROFILE = [[2000, 400], [1000, 800]]
# (id, cable, home, size): two modules an edge, facing into the cell.
MODULES = [
    ("m1", "south", (350, 150), (110, 110)), ("m2", "south", (850, 200), (110, 110)),
    ("m3", "north", (350, 750), (110, 110)), ("m4", "north", (850, 720), (110, 110)),
    ("m5", "west", (150, 450), (100, 120)), ("m6", "west", (150, 620), (100, 120)),
    ("m7", "east", (1050, 400), (100, 120)), ("m8", "east", (1050, 560), (100, 120)),
]


def demo_world() -> dict:
    """The demo cell as a scenario document, without requests."""
    return {"name": "demo cell", "workspace": {"width": WIDTH, "height": HEIGHT, "clearance": 2.0},
            "modules": [{"id": i, "size": list(s), "cable": c, "at": list(a)} for i, c, a, s in MODULES],
            "profile": PROFILE}
