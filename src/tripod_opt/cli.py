"""Command line: `tripod-opt run EXPERIMENT.toml`, `tripod-opt sweep STUDY.toml` (and `tripod-opt check`).

Exit statuses of `run`: 0 ok, 1 no optimum (diagnosed when infeasible), 2 bad input, 4 a configured limit
broken between the optimiser's points, 130 interrupted (experiment.py's docstring, README "Exit statuses").
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path

from tripod_opt.config.errors import ConfigError
from tripod_opt.config.load import load_config
from tripod_opt.config.sections import Config
from tripod_opt.experiment import EXIT_BAD_INPUT, EXIT_INTERRUPTED, Log, prepare, run_experiment
from tripod_opt.model.kinematics import UnreachableError
from tripod_opt.outputs.results import ResultsFolderError, check_results_folder


def get_argument_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tripod-opt", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run an experiment and write results/<experiment>/")
    run.add_argument("config", type=Path, help="experiment TOML file (see experiments/, docs/configuration.md)")
    run.add_argument("--results-dir", type=Path, default=Path("results"), help="parent folder of the results")
    talk = run.add_mutually_exclusive_group()
    talk.add_argument("--quiet", action="store_true", help="no progress lines")
    talk.add_argument("--verbose", action="store_true",
                      help="IPOPT's iteration tables on the console too (they are always in ipopt.log)")
    check = sub.add_parser("check", help="validate an experiment file without running it")
    check.add_argument("config", type=Path)
    from tripod_opt.study.command import add_sweep_arguments  # the study layer sits above experiment, beside cli

    add_sweep_arguments(sub.add_parser("sweep", help="run a design study on Dask and write results/<study>/"))
    return parser


def console_ipopt(cfg: Config, verbose: bool) -> Config:
    """IPOPT silent on the console unless `verbose` or the config's own `print_level` asks otherwise; ipopt.log
    in the results folder has its own level (5), so the tables are never lost."""
    if verbose:
        return cfg
    return dataclasses.replace(cfg, ocp=dataclasses.replace(cfg.ocp, ipopt={"print_level": 0, **cfg.ocp.ipopt}))


def check_robot_file(cfg: Config) -> None:
    """A missing URDF named as its field; the loader's FileNotFoundError would be blamed on the config file's
    path, like any other missing file of the run."""
    for field, path in (("robot.urdf", cfg.urdf_path()), ("execution.urdf", cfg.urdf_path(cfg.execution.urdf))):
        if path is not None and not path.is_file():
            raise ConfigError(field, f"no such file: {path}")


def error_line(config: Path, exc: Exception) -> str:
    """The one line of a bad input: the file, then the field (once: a file that cannot be read is the field)."""
    if isinstance(exc, ResultsFolderError):
        return f"tripod-opt: --results-dir: {exc}"
    if isinstance(exc, ConfigError) and exc.field == str(config):
        return f"tripod-opt: {exc}"
    return f"tripod-opt: {config}: {exc}"


def main(argv: list[str] | None = None) -> int:
    args = get_argument_parser().parse_args(argv)
    try:
        if args.command == "sweep":
            from tripod_opt.study.command import sweep_main

            return sweep_main(args)
        cfg = load_config(args.config)
        check_robot_file(cfg)
        if args.command == "check":
            prepare(cfg)
            print(f"{args.config}: ok")
            return 0
        check_results_folder(args.results_dir / cfg.experiment.name)
        log = Log(echo=None if args.quiet else print)
        return run_experiment(console_ipopt(cfg, args.verbose), args.results_dir, log)
    except (ConfigError, UnreachableError, ResultsFolderError) as exc:
        print(error_line(args.config, exc), file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:  # the staging folder is gone already (results.staged_folder), the old results kept
        print(f"tripod-opt: {args.config}: interrupted; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED


def entry() -> None:
    """The `tripod-opt` command: `main`, then the end of the process.

    A run leaves its built NLPs (CasADi's symbolic graphs and solvers), Pinocchio's models and Matplotlib's
    state in memory, and the interpreter's teardown frees them object by object: 0.5–0.8 s after the results
    are complete (measured on the headline run, a twentieth of it). By then every file of the run is closed and
    in place (written atomically, IPOPT's log flushed at the end of its solve) and nothing has exit work that
    matters, so `run` and `check` flush the console and end the process at once. `sweep` exits normally: its
    Dask cluster is shut down by its exit handlers.
    """
    status = main()
    if sys.argv[1:2] == ["sweep"]:
        sys.exit(status)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


if __name__ == "__main__":
    entry()
