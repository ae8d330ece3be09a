"""The executions of a gait on many samples, in chunks, in parallel on Dask (`tripod_opt.cluster`).

A job is one gait and a chunk of sample indices (−1: the nominal execution, no errors): plain data a worker
process can take. The worker loads the execution robot once, draws each sample's errors from the seed
(`errors.draw_errors`: a function of (seed, index) alone), executes the chunk as one lockstep batch (`rollout`)
and judges each sample (`outcome`). The results come back by sample index, so they do not depend on the
number of workers, on the chunks, or on which worker ran what: every sample's arithmetic is its own.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tripod_opt.config.execution_sections import RobustnessConfig
from tripod_opt.config.hardware_sections import GripConfig
from tripod_opt.execution.errors import draw_errors, no_errors, perturbed_robot
from tripod_opt.execution.outcome import assess
from tripod_opt.execution.plan import Grid, Plan
from tripod_opt.execution.rollout import Actuation, SampleRun, execute
from tripod_opt.model.robot import Robot, load_robot

CHUNK_SAMPLES = 50  # samples per job: one batch; larger batches make fewer, longer library calls
NOMINAL = -1


@dataclass(frozen=True)
class ExecutionJob:
    """One gait executed on a chunk of samples (picklable)."""

    plan: Plan
    grid: Grid
    actuation: Actuation
    urdf: str
    armature_kgm2: float
    robustness: RobustnessConfig
    grip: GripConfig
    record_every: int
    max_saturation_s: float
    samples: tuple[int, ...]


@dataclass(frozen=True)
class ChunkResult:
    """A job's samples: records, series over the records (S, K), and the runs worth writing."""

    gait: str
    samples: tuple[int, ...]
    records: list[dict]
    t: np.ndarray  # (K,)
    tracking_error_rad: np.ndarray  # (S, K)
    grip_need_N: np.ndarray  # (S, K)
    worst: SampleRun | None  # the sample (not nominal) with the smallest min ZMP margin
    worst_sample: int | None
    nominal: SampleRun | None
    elapsed_s: float  # wall time of the job on its worker
    cpu_s: float  # CPU time of the worker process for the job (what a loaded machine does not stretch)


@functools.lru_cache(maxsize=4)
def execution_robot(urdf: str, armature_kgm2: float) -> Robot:
    """The robot of a job, loaded once per process."""
    return load_robot(Path(urdf), armature_kgm2)


def run_job(job: ExecutionJob) -> ChunkResult:
    """Execute and judge the job's samples (module docstring)."""
    start, cpu = time.perf_counter(), time.process_time()
    robot = execution_robot(job.urdf, job.armature_kgm2)
    commands = job.grid.command_t.size
    errors = [no_errors(commands) if k == NOMINAL else draw_errors(job.robustness, k, commands) for k in job.samples]
    robots = [perturbed_robot(robot, e) for e in errors]
    runs = execute(job.plan, job.grid, job.actuation, robots, errors, job.record_every, job.max_saturation_s)
    outcomes = [assess(job.plan, r, run, e, job.grip) for r, run, e in zip(robots, runs, errors)]
    sampled = [i for i, k in enumerate(job.samples) if k != NOMINAL]
    worst = min(sampled, key=lambda i: outcomes[i].record["min_zmp_margin_m"]) if sampled else None
    nominal = [runs[i] for i, k in enumerate(job.samples) if k == NOMINAL]
    return ChunkResult(job.plan.name, job.samples, [o.record for o in outcomes], runs[0].t,
                       np.stack([o.tracking_error_rad for o in outcomes]), np.stack([o.grip_need_N for o in outcomes]),
                       None if worst is None else runs[worst], None if worst is None else job.samples[worst],
                       nominal[0] if nominal else None, time.perf_counter() - start, time.process_time() - cpu)


def chunks(samples: int, workers: int) -> list[tuple[int, ...]]:
    """The nominal execution and sample indices 0 … samples − 1 in chunks of at most CHUNK_SAMPLES (the nominal
    rides with the first), at least one per worker."""
    size = max(1, min(CHUNK_SAMPLES, -(-samples // max(1, workers))))
    out = [tuple(range(k, min(samples, k + size))) for k in range(0, samples, size)] or [()]
    return [(NOMINAL, *out[0]), *out[1:]]


def run_jobs(jobs: list[ExecutionJob], workers: int, scheduler: str = "",
             progress: Callable[[str], None] | None = None) -> list[ChunkResult]:
    """Every job, in this process (`workers` = 1 and no scheduler) or on a Dask cluster; in the jobs' order."""
    if workers == 1 and not scheduler:
        return [run_job(job) for job in jobs]
    from distributed import as_completed

    from tripod_opt.cluster import open_client

    client, cluster = open_client(scheduler, workers)
    try:
        futures = [client.submit(run_job, job, pure=False) for job in jobs]
        done = 0
        for _ in as_completed(futures):
            done += 1
            if progress is not None:
                progress(f"execution: {done} of {len(jobs)} chunks done")
        return [f.result() for f in futures]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
