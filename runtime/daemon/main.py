"""`tether run`: the daemon's process, its event loop and its life.

One asyncio loop runs everything under one TaskGroup (nothing is fired and
forgotten): the control loop, the lease reaper, the displacement searches
(their computing on one worker thread) and the HTTP server. The
control loop runs a cycle on the periodic tick (100 Hz by default), sooner
when the engine wants one (a motion's end) or a request waits to be
decided (it was acknowledged once its arrival was journaled, and nudges
the loop). Correctness never depends on tick jitter: the
controller gets whole paths and moves modules by the kinematics; the
lateness of every tick is measured and reported in /v1/state.

After start-up the garbage collector is frozen (what start-up allocated is
never scanned again) and switched off while serving: the daemon's own
steps make no cyclic garbage (a test keeps it so), so reference counting
frees everything, and an automatic collection would only pause a cycle for
tens of milliseconds (it traverses every young object). A collection runs
only when the cell is idle (no motion under way) and enough has built up
since the last one, and what survives it is frozen too.

SIGTERM or Ctrl-C stop it cleanly: WebSockets closed with 1001, the
controller stopped, the journal closed, within a tick or two.
"""

from __future__ import annotations

import asyncio
import gc
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path

from aiohttp import web

from tether.runtime.daemon.api import close_sockets, make_app
from tether.runtime.daemon.core import Daemon

TICK = 0.01        # s: the control loop's period (100 Hz)
LEASE_CHECK = 0.2  # s between looks at the sessions' leases
GC_BACKLOG = 200_000   # tracked objects allocated since the last collection before an idle one runs
SWITCH = 0.0005    # s: the interpreter's switch interval while serving (see serve)


async def control_loop(daemon: Daemon, stop: asyncio.Event, tick: float = TICK) -> None:
    loop = asyncio.get_running_loop()
    nxt = loop.time() + tick
    while not stop.is_set():
        deadline = nxt
        if daemon.wanted is not None:
            deadline = min(deadline, loop.time() + max(0.0, daemon.wanted - daemon.clock.now()))
        try:   # until the tick, or sooner when a request waits to be decided
            await asyncio.wait_for(daemon.nudged.wait(), max(0.0, deadline - loop.time()))
            ticked = False
        except TimeoutError:
            ticked = True
        woke = loop.time()
        if ticked:   # a tick's lateness; a nudge has none
            daemon.stats.lateness.append(max(0.0, woke - deadline))
        daemon.nudged.clear()
        await daemon.cycle()
        while nxt <= woke:
            nxt += tick


async def lease_loop(daemon: Daemon, stop: asyncio.Event) -> None:
    """Leases, and the collector's housekeeping, off the control loop's path."""
    while not stop.is_set():
        await asyncio.sleep(LEASE_CHECK)
        await daemon.expire_leases()
        if gc.get_count()[0] > GC_BACKLOG and not daemon.busy():
            gc.collect()
            gc.freeze()


async def serve(daemon: Daemon, host: str, port: int, stop: asyncio.Event, tick: float = TICK,
                ready: Callable[[str], None] | None = None) -> None:
    app = make_app(daemon)
    runner = web.AppRunner(app, handle_signals=False, access_log=None)
    await runner.setup()
    site = web.TCPSite(runner, host, port)
    await site.start()
    port = site._server.sockets[0].getsockname()[1] if port == 0 else port
    if ready is not None:
        ready(f"http://{host}:{port}/")
    gc.collect()
    gc.freeze()
    gc.disable()
    # A search on the worker thread holds the interpreter for at most this
    # long before the loop's thread gets it back (the default is 5 ms).
    switch = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH)
    watch = _gc_watch(daemon)
    gc.callbacks.append(watch)
    try:
        async with asyncio.TaskGroup() as tg:
            tg.create_task(control_loop(daemon, stop, tick))
            tg.create_task(lease_loop(daemon, stop))
            searcher = tg.create_task(daemon.search())
            await stop.wait()
            searcher.cancel()   # it waits for work for ever; the other two see stop
    finally:
        gc.callbacks.remove(watch)
        gc.enable()
        sys.setswitchinterval(switch)
        await close_sockets(app)
        await runner.cleanup()
        await daemon.close()


def _gc_watch(daemon: Daemon) -> Callable:
    """Every collection's pause, into the statistics /v1/state reports."""
    began = [0.0]

    def watch(phase: str, info: dict) -> None:
        if phase == "start":
            began[0] = time.perf_counter()
        else:
            took = time.perf_counter() - began[0]
            daemon.stats.gc_pauses.append(took)
            daemon.stats.collections(info["generation"], took, info["collected"])
    return watch


def run(data: Path, world_doc: dict | None, host: str, port: int, lease: float, durable: bool,
        controller: Path | None = None, use_uvloop: bool = False, out=sys.stdout) -> int:
    async def main() -> None:
        daemon = await Daemon.open(data, world_doc, lease=lease, durable=durable, controller=controller)
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)

        def ready(url: str) -> None:
            print(f"tether: serving {url} (journal {daemon.journal.path}; controller: {daemon.driver.describe()}; "
                  "Ctrl-C stops)", file=out, flush=True)
        await serve(daemon, host, port, stop, ready=ready)

    if use_uvloop:
        import uvloop
        uvloop.run(main())
    else:
        asyncio.run(main())
    print("tether: stopped", file=out, flush=True)
    return 0


def run_simulator(socket_path: Path, positions: dict, out=sys.stdout) -> int:
    """`tether sim`: the simulator as its own process, until SIGTERM or Ctrl-C."""
    from tether.runtime.drivers.remote import serve_simulator

    async def main() -> None:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)
        await serve_simulator(socket_path, positions, stop, ready=lambda p: print(
            f"tether sim: serving {len(positions)} modules on {p} (Ctrl-C stops)", file=out, flush=True))

    asyncio.run(main())
    print("tether sim: stopped", file=out, flush=True)
    return 0
