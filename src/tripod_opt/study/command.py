"""`tripod-opt sweep STUDY.toml`: load the study, run its unfinished points, write the outputs, exit status.

Exit 0 when every point has finished (points that failed are results, recorded in the table), 130 when the
sweep was interrupted (the finished points are kept: the same command resumes), 2 for a bad study file
(raised as ConfigError to `cli.main`, which reports it in one line), 3 when the scheduler does not answer.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tripod_opt.config.errors import ConfigError
from tripod_opt.experiment import EXIT_INTERRUPTED
from tripod_opt.study.report import write_study_outputs
from tripod_opt.study.runner import run_sweep
from tripod_opt.study.spec import MAX_LOCAL_WORKERS, load_study

EXIT_NO_CLUSTER = 3  # the scheduler given did not answer: nothing ran


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("config", metavar="STUDY", type=Path, help="study TOML file (see studies/)")
    parser.add_argument("--results-dir", type=Path, default=Path("results"), help="parent folder of the results")
    parser.add_argument("--scheduler", default=None,
                        help="Dask scheduler address (default: the study file's, else a local cluster)")
    parser.add_argument("--workers", type=int, default=None, help="local cluster workers (1 or 2)")
    parser.add_argument("--retry-failed", action="store_true", help="run unsolved and failed points again")


def sweep_main(args: argparse.Namespace) -> int:
    spec = load_study(args.config)
    if args.workers is not None and not 1 <= args.workers <= MAX_LOCAL_WORKERS:
        raise ConfigError("--workers", f"must be 1 … {MAX_LOCAL_WORKERS} (the machine is shared), got {args.workers}")
    try:
        result = run_sweep(spec, args.results_dir, scheduler=args.scheduler, workers=args.workers,
                           retry_failed=args.retry_failed)
    except OSError as exc:  # a scheduler address that does not answer
        print(f"tripod-opt: {args.config}: cannot reach the Dask scheduler: {exc}", file=sys.stderr)
        return EXIT_NO_CLUSTER
    written = write_study_outputs(result)
    if written:
        print(f"{spec.name}: {len(result.records)} of {len(result.points)} points in {result.folder}/ "
              f"({len(result.ran)} run now, {len(result.failed)} without an optimum)")
    return EXIT_INTERRUPTED if result.interrupted else 0
