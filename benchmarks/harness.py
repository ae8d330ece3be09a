"""What the benchmark scripts share: the best time of a call, and silencing what the C libraries print.

Imported by the scripts beside it (`from harness import best_time_s`): a script run as
`python benchmarks/x.py` has this folder first on its path.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterator

import numpy as np


def best_time_s(fun: Callable[[], object], repeats: int = 5, min_repeat_s: float = 0.2) -> float:
    """Best over `repeats` of the mean time of one call, each repeat lasting ≥ min_repeat_s."""
    fun()
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < min_repeat_s:
        fun()
        count += 1
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(count):
            fun()
        best = min(best, (time.perf_counter() - start) / count)
    return best


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """Silence file descriptor 1 (IPOPT's banner and CasADi's tables), keep Python's own prints."""
    sys.stdout.flush()
    saved = os.dup(1)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 1)
        try:
            yield
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)
