"""`tether plan`: the first request of a scenario, planned in the world as given.

The world is the scheduler's own at time 0 (initial_state), the request is
judged by the scheduler's own legality rule (submit_request), and the path
is planned in the COMMITTED perspective (§3.2, scheduler.placements):
moving modules sweep the rest of their path, standing modules stand. So
`plan` answers what step 1 of §3.3.1 would find, by the same code. The
answer is the JSON of docs/design.md §8: ``{"path": [[x, y], ...]}`` or
``{"path": null, "reason": ...}``.
"""

from __future__ import annotations

from dataclasses import replace

from tether.model.attributes import Attribute
from tether.model.errors import ScenarioError
from tether.model.geometry import ContourGeometry
from tether.model.scheduler import Perspective, initial_state, placements, submit_request
from tether.model.world import Scenario


def plan_answer(scenario: Scenario) -> dict:
    if not scenario.requests:
        raise ScenarioError("requests", [], "tether plan needs at least one request (it plans the first)")
    geo = ContourGeometry.of(scenario)
    state = initial_state(scenario)
    step = submit_request(state, replace(scenario.requests[0], id=None), 0.0, geo.inside)
    entry = step.state.requests[step.events[0].request]
    if entry.reason is not None and entry.status.value == "pending":   # illegal: the scheduler's verdict
        return {"path": None, "reason": entry.reason}
    u = state.modules[entry.module]
    if u.move is not None:
        return {"path": None, "reason": f"module {u.id!r} is moving (it has the rest of a path)"}
    world = placements(state, Perspective.COMMITTED, 0.0, exclude=u.id)
    result = geo.plan(u.id, u.at, entry.to, world, entry.has(Attribute.STRAIGHT_LINE))
    if result.path is None:
        return {"path": None, "reason": result.reason}
    return {"path": [list(p) for p in result.path]}
