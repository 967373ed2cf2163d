"""The simulator in the daemon's own process, behind the async :class:`Driver` seam.

Every call is answered at once by the kinematic simulator
(tether.runtime.drivers.simulated) on the daemon's own clock. When the
daemon stops, so does this simulator: a restarted daemon builds a new one
from the journal and hands it the paths that were under way with their
start times, so the modules are where the kinematics put them (the
simulated counterpart of hardware that kept moving).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from tether.model.kinematics import Profile
from tether.runtime.clock import Clock
from tether.runtime.drivers.controller import Report, Running
from tether.runtime.drivers.simulated import SimulatedController


class LocalDriver:
    def __init__(self, positions: Mapping[str, Sequence[float]], clock: Clock) -> None:
        self.clock = clock
        self.sim = SimulatedController(positions, clock)

    async def sync(self) -> Report:
        now, completed, positions, running = self.sim.snapshot()
        return Report(now, positions, {m: Running(mo.points, mo.start) for m, mo in running.items()},
                      tuple(completed))

    async def execute(self, module_id: str, path_points: Sequence[Sequence[float]], profile: Profile,
                      start: float) -> None:
        self.sim.execute(module_id, path_points, profile, start=start)

    async def stop(self, module_id: str | None = None) -> None:
        self.sim.stop(module_id)

    async def inject(self, module_id: str, kind: str, rate: Sequence[float] = (0.0, 0.0)) -> None:
        self.sim.inject(module_id, kind, rate)

    async def close(self) -> None:
        pass

    def describe(self) -> str:
        return "the simulator in this process"


