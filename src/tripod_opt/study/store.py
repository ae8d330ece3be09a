"""The incremental store of a study: one finished record per config hash, in `results/<study>/points/`.

A point's identity is the hash of its full experiment config (every field, defaults included, so two study
files that spell the same config differently share results), minus the experiment's name, with the URDF
named by the SHA-256 of its content (an edited robot is another config), and `STORE_VERSION`. A finished
point is `<hash>.json` (its record) and, when it was solved, `<hash>.npz` (its warm start for neighbours).
Both are written under a temporary name and renamed; the .npz first, so a .json never points at a missing
or half-written solution. A point whose .json exists is not run again, which is what makes an interrupted
sweep resume where it stopped.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from tripod_opt.outputs.drawing import atomic_write
from tripod_opt.study.warm import WarmStart

STORE_VERSION = 1  # bump when a record's meaning changes: every stored point is then run again
HASH_CHARS = 16


def write_text_atomic(path: Path, text: str) -> Path:
    """Write `text` under a temporary name beside `path`, then rename: a reader never sees half a file."""
    return atomic_write(path, lambda tmp: tmp.write_text(text))


def json_ready(value: Any) -> Any:
    """Plain JSON values: NumPy scalars and arrays as numbers and lists, inf and NaN as null (JSON has neither)."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    return value


def _urdf_digest(path: str) -> str:
    try:
        return "sha256:" + hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return f"missing:{path}"  # the point then fails as bad input; its record still has a stable key


def config_hash(table: dict) -> str:
    """Hash of a full experiment table: what determines a point's result."""
    canon = copy.deepcopy(table)
    canon["experiment"].pop("name", None)
    if canon["robot"].get("urdf"):
        canon["robot"]["urdf"] = _urdf_digest(canon["robot"]["urdf"])
    text = json.dumps({"store_version": STORE_VERSION, "config": canon}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:HASH_CHARS]


class PointStore:
    """Finished points of one study folder, keyed by config hash."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)

    def _json(self, key: str) -> Path:
        return self.folder / f"{key}.json"

    def _npz(self, key: str) -> Path:
        return self.folder / f"{key}.npz"

    def load(self, key: str) -> dict | None:
        """The finished record of `key`, or None (never run, or a file that cannot be read)."""
        try:
            return json.loads(self._json(key).read_text())
        except (OSError, json.JSONDecodeError):
            return None

    def load_warm(self, key: str) -> WarmStart | None:
        path = self._npz(key)
        if not path.exists():
            return None
        with np.load(path) as arrays:
            return WarmStart.from_arrays(arrays)

    def save(self, key: str, record: dict, warm: WarmStart | None) -> None:
        """Store a finished point: its warm start (if solved), then its record, each written atomically."""
        self.folder.mkdir(parents=True, exist_ok=True)
        if warm is not None:
            atomic_write(self._npz(key), lambda tmp: np.savez_compressed(tmp, **warm.arrays()))
        else:
            self._npz(key).unlink(missing_ok=True)
        write_text_atomic(self._json(key), json.dumps(json_ready(record), indent=1) + "\n")

    def forget(self, key: str) -> None:
        """Drop a point, so the next sweep runs it again."""
        self._json(key).unlink(missing_ok=True)
        self._npz(key).unlink(missing_ok=True)
