"""Run a study on Dask: every unfinished point as a task, warm-started from its planned neighbour.

One code path for both places a study can run: a `LocalCluster` of at most two single-threaded worker
processes on this machine (the default), or an existing cluster when a scheduler address is given (in the
study file or on the command line); `tripod_opt.cluster` opens either, for the execution's Monte Carlo too.
Workers get plain data (`point.PointTask`) and return plain data (`point.PointOutcome`); a point's neighbour
is passed as its Dask future, so a child is scheduled as soon as its parent is done, on whichever worker is
free, and the solution moves between workers, not through files. Only the client touches the results folder:
it stores each point the moment it finishes (`store`), so an interrupted sweep (Ctrl-C) loses only the points
that were running, and the next run resumes.
"""

from __future__ import annotations

import dataclasses
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np

from tripod_opt.cluster import open_client
from tripod_opt.study.neighbours import plan_parents, run_order
from tripod_opt.study.point import PROGRESS_TOPIC, PointOutcome, PointTask, run_point
from tripod_opt.study.progress import FAILED, Progress
from tripod_opt.study.spec import Point, StudySpec, expand
from tripod_opt.study.store import PointStore, config_hash


@dataclass(frozen=True)
class SweepResult:
    spec: StudySpec
    points: tuple[Point, ...]
    records: dict[int, dict]  # point index → record, for every finished point (this run or earlier)
    ran: tuple[int, ...]  # the points run by this call
    interrupted: bool
    folder: Path

    @property
    def failed(self) -> list[int]:
        return [i for i, r in self.records.items() if r["status"] != "solved"]


def _summary_line(point: Point, record: dict) -> str:
    opt = record.get("gaits", {}).get("optimal", {})
    base = record.get("gaits", {}).get("baseline", {})
    text = f"point {point.index:>3} [{point.label}]: {record['status']}"
    if record["status"] == "solved":
        ratio = opt["tau_sq_integral_N2m2s"] / base["tau_sq_integral_N2m2s"]
        text += f", ∫τ² {opt['tau_sq_integral_N2m2s']:.4g} N²m²s ({ratio:.3f} of the baseline), "
        if "grip" in opt:
            least = opt["grip"]["least_adhesion_N"]
            text += "least F_adh " + ("∞" if least is None else f"{least:.3f} N") + ", "
        text += f"{opt['solver']['iterations']} it, {record['wall_time_s']:.1f} s"
    elif record.get("message"):
        text += f": {record['message'].splitlines()[0][:160]}"
    return text


def _renumbered(record: dict, point: Point, index_of_key: dict[str, int]) -> dict:
    """A stored record under this study's numbering: the same config may have had another index when it ran
    (values added to an axis), and so may the neighbour it started from (found by its config hash)."""
    out = {**record, "point": point.index, "label": point.label, "values": dict(point.values)}
    warm = record.get("warm_start")
    if warm and warm.get("from_point") is not None and "from_config_hash" in warm:
        out["warm_start"] = {**warm, "from_point": index_of_key.get(warm.get("from_config_hash"))}
    return out


def _worker_lost(point: Point, key: str, exc: BaseException) -> dict:
    """The record of a point whose task died with its worker: shown in this run's table, not stored."""
    return {"point": point.index, "config_hash": key, "label": point.label, "values": dict(point.values),
            "status": "error", "message": f"task failed: {type(exc).__name__}: {exc}", "wall_time_s": None}


def run_sweep(spec: StudySpec, results_root: Path, scheduler: str | None = None, workers: int | None = None,
              retry_failed: bool = False, stream: TextIO | None = None, live: bool | None = None,
              on_finished: Callable[[PointOutcome], None] | None = None) -> SweepResult:
    """Run every point of `spec` that has no finished record in `results_root/<study>/points/`.

    `scheduler` and `workers` override the study file's; `retry_failed` runs unsolved and failed points
    again; `on_finished` is called with each outcome after it is stored (tests interrupt a sweep there).
    """
    folder = Path(results_root) / spec.name
    store = PointStore(folder / "points")
    points = expand(spec)
    keys = {p.index: config_hash(p.table) for p in points}
    records: dict[int, dict] = {}
    progress = Progress(len(points), stream, live)
    index_of_key = {key: i for i, key in keys.items()}
    for p in points:
        record = store.load(keys[p.index])
        if record is not None and not (retry_failed and record["status"] != "solved"):
            records[p.index] = _renumbered(record, p, index_of_key)
            progress.cached(p.index, record["status"] in FAILED)
    parents = plan_parents(points, spec.axes) if spec.warm_start else {p.index: None for p in points}
    todo = [i for i in run_order(parents) if i not in records]
    ran: list[int] = []
    interrupted = False
    if not todo:
        progress.show(f"{spec.name}: all {len(points)} points already finished")
        progress.close()
        return SweepResult(spec, points, records, (), False, folder)

    address = spec.scheduler if scheduler is None else scheduler
    n_workers = min(spec.workers if workers is None else workers, len(todo))
    progress.show(f"{spec.name}: {len(todo)} of {len(points)} points to run on "
                  + (f"the Dask scheduler {address}" if address else f"a local Dask cluster of {n_workers} workers"))
    client, cluster = open_client(address, n_workers)
    run_id = uuid.uuid4().hex[:8]  # task keys unique per sweep, so a long-lived cluster never mixes two runs
    futures = {}
    try:
        client.subscribe_topic(PROGRESS_TOPIC, lambda event: progress.running(int(event[1]["point"])))
        for i in todo:
            p, parent = points[i], parents[i]
            if parent is None:
                neighbour = None
            elif parent in futures:
                neighbour = futures[parent]
            else:
                neighbour = store.load_warm(keys[parent])
                if neighbour is not None and not neighbour.from_key:  # stored before warm starts knew their hash
                    neighbour = dataclasses.replace(neighbour, key=np.asarray(keys[parent]))
            task = PointTask(i, keys[i], p.label, dict(p.values), p.table, spec.source)
            futures[i] = client.submit(run_point, task, neighbour, key=f"point-{i:03d}-{keys[i]}-{run_id}",
                                       pure=False)
        index_of = {f.key: i for i, f in futures.items()}
        from distributed import as_completed

        for future in as_completed(list(futures.values())):
            i = index_of[future.key]
            try:
                outcome = future.result()
            except Exception as exc:  # noqa: BLE001 — a worker lost with its task: recorded, retried next run
                records[i] = _worker_lost(points[i], keys[i], exc)
            else:
                store.save(outcome.key, outcome.record, outcome.warm)
                records[i] = outcome.record
                ran.append(i)
                if on_finished is not None:
                    on_finished(outcome)
            progress.finished(i, records[i]["status"], _summary_line(points[i], records[i]))
    except KeyboardInterrupt:
        interrupted = True
        progress.interrupted()
        progress.show(f"interrupted: {len(ran)} finished point(s) of this run are stored; "
                      "run the same command again to resume")
    finally:
        client.cancel(list(futures.values()), force=True)
        client.close()
        if cluster is not None:
            cluster.close()
    progress.close()
    return SweepResult(spec, points, records, tuple(ran), interrupted, folder)
