"""The results folder contract (docs/model.md "Outputs"), written whole or not at all.

Everything of a run goes into a hidden temporary folder beside
`results/<experiment>/`; only when the run has finished is it renamed into
place (replacing an older run), so a reader never sees a half-written folder.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from tripod_opt.analysis.metrics import GaitAnalysis


def _json_safe(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None  # JSON has no inf/NaN; a degenerate ZMP margin reads as null
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.generic):
        return _json_safe(value.item())
    return value


def write_json(path: Path, data: dict) -> None:
    path.write_text(json.dumps(_json_safe(data), indent=2) + "\n")


def write_trajectory(path: Path, analysis: GaitAnalysis) -> None:
    """`trajectory_<gait>.npz` with the arrays of the contract."""
    tr = analysis.traj
    np.savez_compressed(
        path, t=tr.t, q=tr.q, v=tr.v, a=tr.a, tau=analysis.torques.tau,
        contact_forces=analysis.torques.contact_forces, footholds=tr.footholds, phase=tr.phase,
        swing_leg=tr.swing_leg, zmp_s=analysis.zmp.s,
    )


@contextmanager
def staged_folder(final: Path):
    """Yield a temporary folder; on normal exit it replaces `final`, on error it is removed."""
    final.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=final.parent))
    try:
        yield staging
    except BaseException:  # KeyboardInterrupt too: an interrupted run leaves nothing behind
        with _sigint_deferred():  # a second Ctrl-C must not stop the clean-up half way
            shutil.rmtree(staging, ignore_errors=True)
        raise
    with _sigint_deferred():  # Ctrl-C between the two renames would leave neither folder in place
        old = None
        if final.exists():
            old = final.parent / f".{final.name}.old-{os.getpid()}"
            os.replace(final, old)
        os.replace(staging, final)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)


@contextmanager
def _sigint_deferred():
    """SIGINT held back while the block runs, then handled as it would have been (KeyboardInterrupt).

    A Python-level handler, not a blocked signal mask: the C signal may land in any thread (BLAS, CasADi), but
    Python runs handlers in the main thread only, so only the main thread can defer them."""
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGINT) is None:
        yield  # None: a handler installed outside Python, which could not be put back
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, _frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught and callable(previous):
        previous(signal.SIGINT, None)
