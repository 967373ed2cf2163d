"""The displacement search (§3.3.1 step 3) against the exhaustive oracle (issue 15).

tether.verify.oracle shares no code with the model: on small worlds it
decides by exhaustion (over its discretization) whether at most three
moves serve a request whose module has no path, and how. Here tether's
own scheduler runs seeded instances of each class the oracle solves (one
displacement, two independent ones, a cascade of two: tether.verify.
instances) as ``tether schedule`` runs them, and must serve them; every
run must be safe as ``make soak`` judges it (no two shadows ever overlap by
the rectangle monitor, the trace validates, the Quiesce explains every
waiting request), and every module it displaces must have stood where
another move of the request's chain sweeps, by the oracle's geometry.
bench/displacement.py runs the same on more instances and reports the
shares; the search before issue 15 served 98%, 92% and 70% of them (seed
1, 40 a class), and fails here.
"""

from __future__ import annotations

import pytest

from bench.displacement import run_tether
from tether.verify.instances import CLASSES, instances

SEED, PER_CLASS = 7, 12


@pytest.fixture(scope="module")
def generated():
    found, _ = instances(SEED, PER_CLASS)
    return found


@pytest.mark.parametrize("kind", CLASSES)
def test_tether_serves_what_the_oracle_solves(generated, kind):
    docs = generated[kind]
    assert len(docs) == PER_CLASS
    runs = {d["name"]: run_tether(d) for d in docs}
    missed = {n: r["why"] for n, r in runs.items() if not r["served"]}
    unsafe = {n: r["unsafe"] for n, r in runs.items() if r["unsafe"]}
    unneeded = {n: r["unneeded"] for n, r in runs.items() if r["unneeded"]}
    assert not unsafe, unsafe
    assert not unneeded, unneeded
    assert not missed, missed


# --- the place a displaced module goes to (geometry.displacement) ---------------------

def _cell(*mods):
    from tether.model.geometry import ContourGeometry
    from tether.model.kinematics import Profile
    from tether.model.world import Workspace
    return ContourGeometry(Workspace(1200, 600, 0.0), {m.id: m for m in mods},
                           Profile.from_pairs([[2000, 400], [1000, 800]]))


def _south(mid, at, size=(100, 100)):
    from tether.model.world import Edge, Module
    return Module(mid, size, Edge.SOUTH, at)


def test_a_displaced_module_prefers_a_place_that_displaces_nobody():
    """o (south cable, x 550..650) must clear the parent's sweep (x 520..620).
    To the right, 70 mm away, the nearest place overlaps B; to the left,
    130 mm away, nobody stands: o goes left (the nearest place that
    displaces nobody), not onto B."""
    from tether.model.cspace import Stand, Sweep
    o, b, p = _south("o", (600, 300)), _south("b", (760, 300)), _south("p", (570, 500))
    geo = _cell(o, b, p)
    place = geo.displacement("o", o.at, {"b": Stand(b.at)}, [("p", Sweep(((570, 500), (570, 510))))], {})
    assert place is not None and 465 < place[0] <= 470 and place[1] == 300, place


def test_a_displaced_module_counts_whom_its_way_there_displaces():
    """The same, with E (north cable, a stub hanging down to y = 60 at x
    522..547) between o and the free place on the left: o's way there (along
    its cable edge) would displace E, as the place on the right displaces B.
    Both cost one; the nearer goes, on the right (before issue 15 the place
    clear of everybody at rest was taken, and E had to be displaced too)."""
    from tether.model.cspace import Stand, Sweep
    from tether.model.world import Edge, Module
    o, b, p = _south("o", (600, 300)), _south("b", (760, 300)), _south("p", (570, 500))
    e = Module("e", (25, 25), Edge.NORTH, (534.5, 72.5))
    geo = _cell(o, b, p, e)
    world = {"b": Stand(b.at), "e": Stand(e.at)}
    place = geo.displacement("o", o.at, world, [("p", Sweep(((570, 500), (570, 510))))], {})
    assert place is not None and 670 <= place[0] < 675 and place[1] == 300, place
    assert geo.route("o", o.at, place, world, {})[1] == ("b",)


def test_a_node_with_no_path_around_everybody_takes_the_lowest_path():
    """m (south cable) from (150, 400) to (850, 400), o (north cable)
    hanging down to y = 200 between. Around the fixed modules (none) the
    fastest path is the straight line, which crosses o; the lowest path
    (retract to the cable edge, across, extend) crosses nobody, and is the
    one the search takes (geometry.route), with no module to displace."""
    from tether.model.cspace import Stand
    from tether.model.world import Edge, Module
    m = _south("m", (150, 400))
    o = Module("o", (100, 100), Edge.NORTH, (500, 250))
    geo = _cell(m, o)
    world = {"o": Stand(o.at)}
    found, hit = geo.route("m", m.at, (850, 400), world, {})
    assert found.path == ((150, 400), (150, 50.0), (850, 50.0), (850, 400)) and hit == ()
    assert geo.plan("m", m.at, (850, 400), {}).path == ((150, 400), (850, 400))
    assert geo.hits("m", ((150, 400), (850, 400)), world) == ("o",)
