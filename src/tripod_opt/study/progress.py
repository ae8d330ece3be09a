"""The sweep's progress bar: one symbol per point, so every point's state is visible at a glance.

    [✓✓○○▸▸····✗] 5/12 finished (2 from earlier runs), 2 running, 1 failed, 1:23

· waiting, ▸ running, ✓ solved, ✗ unsolved or bad input, ! error, ○ finished in an earlier run. Each point
that finishes also prints one line (its label, status, ∫τ² ratio, iterations, time). On a terminal the bar
is redrawn in place; otherwise (a log file, CI) only the finished-point lines and a bar after each are
written. Updates come from two threads (the main loop and Dask's event handler), hence the lock.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import TextIO

SYMBOLS = {"pending": "·", "running": "▸", "solved": "✓", "unsolved": "✗", "bad_input": "✗", "error": "!",
           "cached": "○"}
FAILED = ("unsolved", "bad_input", "error")


class Progress:
    def __init__(self, count: int, stream: TextIO | None = None, live: bool | None = None):
        self.states = ["pending"] * count
        self.cached_failed = 0
        self.stream = sys.stderr if stream is None else stream
        self.live = self.stream.isatty() if live is None else live
        self.start = time.perf_counter()
        self._lock = threading.Lock()

    def bar(self) -> str:
        done = sum(s not in ("pending", "running") for s in self.states)
        cached = self.states.count("cached")
        running = self.states.count("running")
        failed = sum(s in FAILED for s in self.states) + self.cached_failed
        minutes, seconds = divmod(int(time.perf_counter() - self.start), 60)
        parts = [f"{done}/{len(self.states)} finished" + (f" ({cached} from earlier runs)" if cached else "")]
        if running:
            parts.append(f"{running} running")
        if failed:
            parts.append(f"{failed} failed")
        return f"[{''.join(SYMBOLS[s] for s in self.states)}] {', '.join(parts)}, {minutes}:{seconds:02d}"

    def _write(self, line: str | None) -> None:
        if self.live:
            text = "\r\x1b[K" + (line + "\n" if line else "") + self.bar()
        elif line:
            text = line + "\n" + self.bar() + "\n"
        else:
            return
        self.stream.write(text)
        self.stream.flush()

    def cached(self, index: int, failed: bool) -> None:
        with self._lock:
            self.states[index] = "cached"
            self.cached_failed += int(failed)

    def running(self, index: int) -> None:
        with self._lock:
            if self.states[index] == "pending":
                self.states[index] = "running"
                self._write(None)

    def interrupted(self) -> None:
        """The running points were cancelled: they wait again (for the next run)."""
        with self._lock:
            self.states = ["pending" if s == "running" else s for s in self.states]

    def finished(self, index: int, state: str, line: str) -> None:
        with self._lock:
            self.states[index] = state
            self._write(line)

    def show(self, line: str) -> None:
        """A message between the bar's updates (the bar is redrawn under it on a terminal)."""
        with self._lock:
            self.stream.write(("\r\x1b[K" if self.live else "") + line + "\n" + (self.bar() if self.live else ""))
            self.stream.flush()

    def close(self) -> None:
        with self._lock:
            if self.live:
                self.stream.write("\r\x1b[K" + self.bar() + "\n")
            else:
                self.stream.write(self.bar() + "\n")
            self.stream.flush()
