"""The results folder contract (docs/model.md "Outputs"), written whole or not at all.

Everything of a run goes into a hidden temporary folder beside
`results/<experiment>/`; only when the run has finished is it renamed into
place (replacing an older run), so a reader never sees a half-written folder.
Files in the old folder that the package does not write (`PACKAGE_FILES`) are
the user's: they are moved into the new folder, never deleted. Folders follow
the umask, like the files in them.
"""

from __future__ import annotations

import fnmatch
import json
import math
import os
import secrets
import shutil
import signal
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from tripod_opt.analysis.metrics import GaitAnalysis
from tripod_opt.motion.trajectory import Trajectory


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


TRAJECTORY_ARRAYS = ("t", "q", "v", "a", "tau", "contact_forces", "footholds", "phase", "swing_leg", "zmp_s")


def write_motion(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """An .npz of the trajectory contract (docs/model.md "Outputs"): exactly `TRAJECTORY_ARRAYS`."""
    if set(arrays) != set(TRAJECTORY_ARRAYS):
        raise ValueError(f"{path.name}: the trajectory contract's arrays are {TRAJECTORY_ARRAYS}, got {sorted(arrays)}")
    np.savez_compressed(path, **{name: arrays[name] for name in TRAJECTORY_ARRAYS})


def write_trajectory(path: Path, analysis: GaitAnalysis) -> None:
    """`trajectory_<gait>.npz` with the arrays of the contract."""
    tr = analysis.traj
    write_motion(path, {"t": tr.t, "q": tr.q, "v": tr.v, "a": tr.a, "tau": analysis.torques.tau,
                        "contact_forces": analysis.torques.contact_forces, "footholds": tr.footholds,
                        "phase": tr.phase, "swing_leg": tr.swing_leg, "zmp_s": analysis.zmp.s})


def read_trajectory(path: Path) -> Trajectory:
    """The motion of a trajectory file of the contract (`write_trajectory`'s arrays t, q, v, a, phase, swing_leg,
    footholds). Raises ValueError naming what is missing or malformed."""
    try:
        with np.load(path) as data:
            arrays = {name: np.asarray(data[name]) for name in ("t", "q", "v", "a", "phase", "swing_leg", "footholds")}
    except KeyError as exc:
        raise ValueError(f"{path} has no array {exc}: not a trajectory file of the output contract") from None
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path} cannot be read as a trajectory file ({exc})") from None
    ints = ("phase", "swing_leg")
    return Trajectory(**{k: v.astype(int) if k in ints else v.astype(float) for k, v in arrays.items()})


@contextmanager
def staged_folder(final: Path):
    """Yield a temporary folder; on normal exit it replaces `final`, on error it is removed."""
    final.parent.mkdir(parents=True, exist_ok=True)
    staging = _new_folder(final)
    try:
        yield staging
    except BaseException:  # KeyboardInterrupt too: an interrupted run leaves nothing behind
        with _sigint_deferred():  # a second Ctrl-C must not stop the clean-up half way
            shutil.rmtree(staging, ignore_errors=True)
        raise
    with _sigint_deferred():  # Ctrl-C between the two renames would leave neither folder in place
        _put_in_place(staging, final)


# What a run writes (docs/model.md "Outputs"); anything else in a results folder is the user's.
PACKAGE_FILES = ("summary.json", "report.md", "run.log", "ipopt.log", "trajectory_*.npz", "start_*.npz", "*.png",
                 "*.gif", "commands_*.csv", "gait_*.h", "replay_*.html", "execution_*.npz", "execution_samples.json")


def written_by_the_package(name: str) -> bool:
    return any(fnmatch.fnmatchcase(name, pattern) for pattern in PACKAGE_FILES)


def _new_folder(final: Path) -> Path:
    """A new hidden folder beside `final`. os.mkdir applies the umask (tempfile.mkdtemp would make it 0700,
    and the rename would carry that mode into results/)."""
    while True:
        path = final.parent / f".{final.name}.{secrets.token_hex(4)}"
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue


def _put_in_place(staging: Path, final: Path) -> None:
    """Rename `staging` to `final`, moving the user's files of an older `final` into it first."""
    if not final.exists():
        os.replace(staging, final)
        return
    for entry in final.iterdir():
        if not written_by_the_package(entry.name) and not (staging / entry.name).exists():
            os.replace(entry, staging / entry.name)  # same file system: a rename, nothing is copied
    old = final.parent / f".{final.name}.old-{os.getpid()}"
    os.replace(final, old)
    os.replace(staging, final)
    shutil.rmtree(old, ignore_errors=True)


class ResultsFolderError(ValueError):
    """`--results-dir` cannot hold the results folder; the message says which path and why."""


def check_results_folder(final: Path) -> None:
    """Raise ResultsFolderError unless a run could write `final` (results/<experiment>), before any solve.

    Every folder missing on the way is made and a probe folder created in the parent, then all of it is
    removed again: trying is the one test that knows about read-only mounts, /proc and /sys, permissions and
    a file where a folder should be.
    """
    final = Path(final)
    if final.exists() and not final.is_dir():
        raise ResultsFolderError(f"{final} exists and is not a folder")
    missing = []
    parent = final.parent
    while not parent.exists():
        if parent.is_symlink():
            raise ResultsFolderError(f"{parent} is a dangling symbolic link")
        missing.append(parent)
        parent = parent.parent
    if not parent.is_dir():
        raise ResultsFolderError(f"{parent} is a file, not a folder")
    made: list[Path] = []
    try:
        for folder in reversed(missing):
            folder.mkdir()
            made.append(folder)
        os.rmdir(tempfile.mkdtemp(prefix=f".{final.name}.probe.", dir=final.parent))
        if final.is_dir() and not os.access(final, os.W_OK | os.X_OK):  # the user's files move out of it
            raise ResultsFolderError(f"{final} is not writable")
    except OSError as exc:
        where = exc.filename or final.parent
        raise ResultsFolderError(f"{where}: cannot write a results folder there ({exc.strerror})") from None
    finally:
        for folder in reversed(made):
            folder.rmdir()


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
