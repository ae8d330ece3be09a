"""Command line: `tripod-opt run EXPERIMENT.toml`, `tripod-opt sweep STUDY.toml` (and `tripod-opt check`).

Exit statuses of `run`: 0 ok, 1 no optimum (diagnosed when infeasible), 2 bad input, 4 a configured limit
broken between the optimiser's points, 130 interrupted (experiment.py's docstring, README "Exit statuses").
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from tripod_opt.config import ConfigError, load_config
from tripod_opt.experiment import EXIT_BAD_INPUT, EXIT_INTERRUPTED, Log, prepare, run_experiment
from tripod_opt.model.kinematics import UnreachableError


def get_argument_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tripod-opt", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run an experiment and write results/<experiment>/")
    run.add_argument("config", type=Path, help="experiment TOML file (see experiments/)")
    run.add_argument("--results-dir", type=Path, default=Path("results"), help="parent folder of the results")
    run.add_argument("--quiet", action="store_true", help="no progress lines")
    check = sub.add_parser("check", help="validate an experiment file without running it")
    check.add_argument("config", type=Path)
    from tripod_opt.study.command import add_sweep_arguments  # the study layer sits above experiment, beside cli

    add_sweep_arguments(sub.add_parser("sweep", help="run a design study on Dask and write results/<study>/"))
    return parser


def main(argv: list[str] | None = None) -> int:
    args = get_argument_parser().parse_args(argv)
    try:
        if args.command == "sweep":
            from tripod_opt.study.command import sweep_main

            return sweep_main(args)
        cfg = load_config(args.config)
        if args.command == "check":
            prepare(cfg)
            print(f"{args.config}: ok")
            return 0
        if args.quiet:  # IPOPT's iteration log too, unless the config asks for it explicitly
            cfg = dataclasses.replace(cfg, ocp=dataclasses.replace(cfg.ocp, ipopt={"print_level": 0, **cfg.ocp.ipopt}))
        log = Log(echo=None if args.quiet else print)
        return run_experiment(cfg, args.results_dir, log)
    except (ConfigError, UnreachableError, FileNotFoundError) as exc:
        print(f"tripod-opt: {args.config}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:  # the staging folder is gone already (results.staged_folder), the old results kept
        print(f"tripod-opt: {args.config}: interrupted; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
