"""`tether plan`: the first request of a scenario, planned in the world as given.

Moving modules sweep the rest of their path, as in the COMMITTED
perspective (§3.2); standing modules stand. The answer is the JSON of
DESIGN.md §8: ``{"path": [[x, y], ...]}`` or ``{"path": null, "reason": ...}``.
"""

from __future__ import annotations

from tether.model.attributes import Attribute, parse_attributes
from tether.model.errors import ScenarioError
from tether.model.geometry import Obstacle, Stand, Sweep, view
from tether.model.planner import plan
from tether.model.world import Scenario


def plan_answer(scenario: Scenario) -> dict:
    if not scenario.requests:
        raise ScenarioError("requests", [], "tether plan needs at least one request (it plans the first)")
    request = scenario.requests[0]
    module = scenario.module(request.module)
    if module is None:
        return {"path": None, "reason": f"unknown module {request.module!r}"}
    attributes = parse_attributes(request.attributes)
    if isinstance(attributes, str):
        return {"path": None, "reason": attributes}
    if module.path is not None:
        return {"path": None, "reason": f"module {module.id!r} is moving (it has the rest of a path)"}
    obstacles = [Obstacle(m, Sweep(m.path) if m.path else Stand(m.at))
                 for m in scenario.modules if m.id != module.id]
    result = plan(view(scenario.workspace, module, obstacles), module.at, request.to, scenario.profile,
                  straight_line=Attribute.STRAIGHT_LINE in attributes)
    if result.path is None:
        return {"path": None, "reason": result.reason}
    return {"path": [list(p) for p in result.path]}
