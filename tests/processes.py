"""The real processes the integration tests talk to: `tether run` and `tether sim`.

Each is started as its own process (the same interpreter's CLI), on a free
loopback port or a Unix socket of the test's own; its stderr goes to a file
beside its journal, read back when it does not start, so that a chatty
process never blocks on a full pipe.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from tether.runtime.drivers.remote import ask

CLI = [sys.executable, "-m", "tether.runtime.cli"]


class Daemon:
    """`tether run` on a journal folder; restartable on the same port and journal."""

    def __init__(self, data: Path, *extra: str) -> None:
        self.data, self.extra, self.port = data, extra, 0
        self.log = data.parent / f"{data.name}.stderr"
        self.start()

    def start(self) -> None:
        """Start (or restart, on the same port and journal)."""
        with open(self.log, "a") as err:
            self.proc = subprocess.Popen(CLI + ["run", "--port", str(self.port), "--data", str(self.data), *self.extra],
                                         stdout=subprocess.PIPE, stderr=err, text=True)
        line = self.proc.stdout.readline()
        assert line.startswith("tether: serving "), line + self.log.read_text()
        self.url = line.split()[2].rstrip("/")
        self.port = int(self.url.rsplit(":", 1)[1])

    def stop(self, sig=signal.SIGTERM) -> float:
        began = time.monotonic()
        self.proc.send_signal(sig)
        self.proc.wait(timeout=10)
        return time.monotonic() - began

    def trace(self) -> list[dict]:
        """The journal's trace (`tether trace`), as events."""
        out = subprocess.run(CLI + ["trace", "--data", str(self.data)], capture_output=True, text=True)
        return [json.loads(line) for line in out.stdout.splitlines() if line.strip()]

    def trace_validates(self) -> str:
        world = subprocess.run(CLI + ["trace", "--data", str(self.data), "--world"], capture_output=True, text=True)
        trace = subprocess.run(CLI + ["trace", "--data", str(self.data)], capture_output=True, text=True)
        w, t = self.data / "world.json", self.data / "trace.jsonl"
        w.write_text(world.stdout)
        t.write_text(trace.stdout)
        out = subprocess.run(CLI + ["validate", str(w), str(t)], capture_output=True, text=True)
        assert out.returncode == 0 and out.stdout.startswith("valid"), out.stdout + out.stderr
        return out.stdout


class Simulator:
    """`tether sim` on a Unix socket."""

    def __init__(self, socket: Path) -> None:
        self.socket = socket
        self.log = socket.parent / f"{socket.name}.stderr"
        with open(self.log, "a") as err:
            self.proc = subprocess.Popen(CLI + ["sim", "--socket", str(socket)], stdout=subprocess.PIPE, stderr=err,
                                         text=True)
        line = self.proc.stdout.readline()
        assert line.startswith("tether sim: serving"), line + self.log.read_text()

    def look(self) -> dict:
        return ask(self.socket, "look")["positions"]

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            self.proc.wait(timeout=10)
