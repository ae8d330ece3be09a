"""How long a whole `tripod-opt run` of the headline experiment takes, and where the time goes.

Run: `.venv/bin/python benchmarks/run_time.py` (`--runs K`, default 3).

Runs `tripod-opt run experiments/optimal_gait.toml` without the GIFs (`output.animation = false`) K times as
a user would, each a new process into a temporary results folder, and prints the medians of:

- the whole process's wall time, from its start to its exit (imports, set-up and exit included);
- each stage, from the time stamps of the run's own log (`run.log`): the baseline, the OCP's build, IPOPT's
  solve, the verification on the fine and the output grids, the forward simulations, the grip and servo
  analysis with the trajectory and command files, the 3-D replays, and the figures;
- the start-up and exit: the whole wall time less the log's last time stamp (the log's clock starts once the
  command has been parsed).

The targets these are compared with are the fast-solves issue's: the fine-grid verification plus the forward
simulation ≤ 2 s, the whole run without the GIF ≤ 5 s. Then K runs without any figure (`output.figures = false`
as well) give the whole run's time with numbers only, for comparison (not the target's run). Times are wall-clock
on this machine; the load average is printed at the start and the end, since a loaded machine stretches them.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENT = ROOT / "experiments" / "optimal_gait.toml"
VERIFY_SIMULATE_TARGET_S, WHOLE_RUN_TARGET_S = 2.0, 5.0

# (stage, the log line that starts it); each stage ends where the next one starts, the last at "results in"
STAGES = (
    ("baseline", "baseline: "),
    ("OCP build", "building the OCP"),
    ("IPOPT solve", "NLP: "),
    ("verification", "verifying on a grid"),
    ("forward simulation", "forward simulation of the optimal torques"),
    ("grip, servo, files", "grip on the wall"),
    ("3-D replays", "3-D replays"),
    ("figures", ("writing ", "no figures")),
)
END = "results in "
LINE = re.compile(r"^\[\s*([0-9.]+) s\] (.*)$")


def config_without_gifs(folder: Path, figures: bool = True) -> Path:
    """The headline experiment with `output.animation = false` (and `output.figures = false` unless `figures`),
    written into `folder`."""
    text = EXPERIMENT.read_text()
    if "output" in tomllib.loads(text):
        raise SystemExit(f"{EXPERIMENT.name} has an [output] table: set animation = false there instead")
    path = folder / ("figures" if figures else "numbers") / EXPERIMENT.name
    path.parent.mkdir()
    path.write_text(text + "\n[output]\nanimation = false\n" + ("" if figures else "figures = false\n"))
    return path


def stage_times(run_log: str) -> dict[str, float]:
    """Seconds per stage from the log's time stamps (the first line of each stage's kind starts it)."""
    starts: dict[str, float] = {}
    end = None
    for line in run_log.splitlines():
        match = LINE.match(line)
        if not match:
            continue
        t, message = float(match.group(1)), match.group(2)
        for name, prefix in STAGES:
            if name not in starts and message.startswith(prefix):  # a str or a tuple of them
                starts[name] = t
        if message.startswith(END):
            end = t
    missing = [name for name, _ in STAGES if name not in starts]
    if missing or end is None:
        raise SystemExit(f"run.log lacks the lines of {missing or ['the end']}: did the run fail?")
    ordered = [name for name, _ in STAGES]
    times = {name: starts[ordered[k + 1]] - starts[name] for k, name in enumerate(ordered[:-1])}
    times[ordered[-1]] = end - starts[ordered[-1]]
    times["log end"] = end
    return times


def one_run(config: Path, results: Path) -> tuple[float, dict[str, float]]:
    command = [sys.executable, "-m", "tripod_opt.cli", "run", str(config), "--results-dir", str(results), "--quiet"]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"tripod-opt run exited with {done.returncode}:\n{done.stderr}")
    name = tomllib.loads(config.read_text())["experiment"]["name"]
    return wall, stage_times((results / name / "run.log").read_text())


def verdict(ok: bool) -> str:
    return "meets" if ok else "MISSES"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="whole runs (a new process each); medians printed")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    print(f"Whole run: tripod-opt run {EXPERIMENT.relative_to(ROOT)} without the GIFs, {args.runs} runs; "
          f"{os.cpu_count()} CPUs, load average {load:.1f}")
    walls, stages, bare = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        config = config_without_gifs(Path(tmp))
        for k in range(args.runs):
            wall, times = one_run(config, Path(tmp) / f"run{k}")
            walls.append(wall)
            stages.append(times)
            print(f"   run {k + 1}: {wall:.2f} s", flush=True)
        numbers = config_without_gifs(Path(tmp), figures=False)
        for k in range(args.runs):
            bare.append(one_run(numbers, Path(tmp) / f"numbers{k}")[0])
            print(f"   run {k + 1} without any figure (output.figures = false): {bare[-1]:.2f} s", flush=True)
    median = {key: statistics.median(s[key] for s in stages) for key in stages[0]}
    wall = statistics.median(walls)
    print(f"\n{'stage (median)':<28}{'s':>7}{'share':>7}")
    for name, _ in STAGES:
        print(f"{name:<28}{median[name]:>7.2f}{median[name] / wall:>7.0%}")
    rest = wall - median["log end"]
    print(f"{'start-up and exit':<28}{rest:>7.2f}{rest / wall:>7.0%}")
    print(f"{'whole process':<28}{wall:>7.2f}")
    checked = median["verification"] + median["forward simulation"]
    print(f"\n   verification + forward simulation {checked:.2f} s ≤ {VERIFY_SIMULATE_TARGET_S:g} s: "
          f"{verdict(checked <= VERIFY_SIMULATE_TARGET_S)}; whole run without the GIFs {wall:.2f} s ≤ "
          f"{WHOLE_RUN_TARGET_S:g} s: {verdict(wall <= WHOLE_RUN_TARGET_S)} (min {min(walls):.2f}, max "
          f"{max(walls):.2f} s)")
    print(f"   without any figure (output.figures = false; not the target's run): {statistics.median(bare):.2f} s "
          f"(min {min(bare):.2f}, max {max(bare):.2f} s)")
    print(f"   load average {load:.1f} at the start, {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
