"""The command line: bad input stops before any work with one line naming the field; runs write whole folders."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tripod_opt import cli, experiment
from tripod_opt.outputs import results

BASELINE = Path(__file__).resolve().parents[1] / "experiments" / "paper_baseline.toml"
SRC = Path(__file__).resolve().parents[1] / "src"
SMALL_OPTIMUM = """
[experiment]
name = "small"
gaits = ["baseline", "optimal"]
[gait]
phases = [
  { swing_leg = 0, duration_s = 0.3 }, { swing_leg = 1, duration_s = 1.7 },
  { swing_leg = 0, duration_s = 0.3 }, { swing_leg = 2, duration_s = 1.7 },
  { swing_leg = 0, duration_s = 0.3 }, { swing_leg = 3, duration_s = 1.7 },
]
[output]
animation = false
figures = false
simulate = false
[ocp]
nodes_per_phase = 3
[ocp.trunk]
mode = "free"
[ocp.ipopt]
print_level = 0
"""
# Runs here draw no figures (a run's dozen PNGs cost about 15 s, four times the rest of a small run), except the one
# test that checks every file of a run is whole, figures included: test_the_command_ends_its_process_at_once_...
# The figures the README promises, drawn from both gaits (forward_simulation_*.png too when the run simulates).
FIGURES = ("fig3_decomposition", "fig4_phase2_torques", "fig5_phase3_torques", "torques_cycle", "zmp",
           "contact_forces", "paths", "gait_strip", "torque_bars", "grip_cycle", "servo")
PNG_START, PNG_END = b"\x89PNG\r\n\x1a\n", b"\x00\x00\x00\x00IEND\xaeB`\x82"  # signature; the empty IEND chunk


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "exp.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(("text", "field"), [
    ('[gait]\nstrid_m = 0.03\n', "gait.strid_m"),
    ('[gait]\nstride_m = "far"\n', "gait.stride_m"),
    ('[[gait.phases]]\nswing_leg = 1\nduration_s = 0.0\n[[gait.phases]]\nswing_leg = 2\nduration_s = 2.0\n'
     '[[gait.phases]]\nswing_leg = 3\nduration_s = 2.0\n', "gait.phases[0].duration_s"),
    ('[gait]\nfootholds_m = [[0.09, 0.05], [-0.25, 0.05], [0.01, -0.11]]\n', "gait.footholds_m[1]"),
    ('[[gait.phases]]\nswing_leg = 1\n[[gait.phases]]\nswing_leg = 2\nduration_s = 2.0\n', "gait.phases[0].duration_s"),
    ('gaits = []\n', "experiment.gaits"),
    ('[ocp.ipopt]\nmax_iterr = 5\n', "ocp.ipopt.max_iterr"),
    ('[ocp]\nnodes_per_phase = 2000\n', "ocp.nodes_per_phase"),
    ('[robot]\nurdf = "no_such.urdf"\n', "robot.urdf"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, text, field):
    results = tmp_path / "results"
    status = cli.main(["run", str(_write(tmp_path, '[experiment]\nname = "bad"\n' + text)),
                       "--results-dir", str(results), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == experiment.EXIT_BAD_INPUT
    assert len(err) == 1 and f": {field}: " in err[0], err
    assert not results.exists() or not any(results.iterdir())


def test_check_validates_without_running(tmp_path, capsys):
    assert cli.main(["check", str(BASELINE)]) == 0
    assert "ok" in capsys.readouterr().out


def test_baseline_run_writes_the_contract_whole(tmp_path):
    cfg_text = BASELINE.read_text().replace("[output]\ndt_s = 0.01",
                                            "[output]\ndt_s = 0.01\nanimation = false\nfigures = false")
    path = _write(tmp_path, cfg_text)
    results = tmp_path / "results"
    assert cli.main(["run", str(path), "--results-dir", str(results), "--quiet"]) == 0
    assert sorted(p.name for p in results.iterdir()) == ["paper_baseline"]  # no staging folder left behind
    out = results / "paper_baseline"
    summary = json.loads((out / "summary.json").read_text())
    base = summary["gaits"]["baseline"]
    for key in ("peak_abs_tau_Nm", "rms_tau_Nm", "tau_sq_integral_N2m2s", "energy_J", "zmp_min_margin_m",
                "max_stance_slip_m", "solver"):
        assert key in base
    assert len(base["peak_abs_tau_Nm"]) == 6 and sorted(base["zmp_min_margin_m"]) == ["0", "1", "2"]
    assert base["zmp_min_margin_m"]["1"] < 0 < base["zmp_min_margin_m"]["0"]  # the paper's phase-2 ZMP is outside
    data = np.load(out / "trajectory_baseline.npz")
    k = data["t"].size
    assert data["q"].shape == (k, 9) and data["tau"].shape == (k, 6) and data["contact_forces"].shape == (k, 3, 2)
    assert np.allclose(np.diff(data["t"]), 0.01)
    assert np.isnan(data["zmp_s"]).sum() == 0  # every sample of the paper's gait is in a swing phase
    for name in ("report.md", "run.log"):  # the figures: test_the_command_ends_its_process_at_once_...
        assert (out / name).stat().st_size > 0


def test_a_failing_run_leaves_no_results(tmp_path, monkeypatch):
    def broken(*_args, **_kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr("tripod_opt.outputs.plots.figure_jobs", broken)
    results = tmp_path / "results"
    with pytest.raises(RuntimeError, match="disk full"):
        cli.main(["run", str(BASELINE), "--results-dir", str(results), "--quiet"])
    assert list(results.iterdir()) == []  # neither the folder nor a half-written staging copy


def test_infeasible_run_is_diagnosed_on_stderr_and_in_the_summary(tmp_path, capsys):
    """The paper's trunk path with the ZMP constraint: exit 1, diagnosis text and summary, no optimal trajectory."""
    path = _write(tmp_path, """
[experiment]
name = "swing_zmp"
gaits = ["baseline", "optimal"]
[output]
animation = false
figures = false
[ocp]
nodes_per_phase = 3
[ocp.ipopt]
print_level = 0
max_iter = 200
""")
    results = tmp_path / "results"
    assert cli.main(["run", str(path), "--results-dir", str(results), "--quiet"]) == experiment.EXIT_INFEASIBLE
    err = capsys.readouterr().err
    assert "zmp in phase 1 (swing leg 2)" in err and "ZMP margin short by" in err
    out = results / "swing_zmp"
    optimal = json.loads((out / "summary.json").read_text())["gaits"]["optimal"]
    assert [s["family"] for s in optimal["diagnosis"]["shortfalls"]] == ["zmp"]
    assert optimal["diagnosis"]["shortfalls"][0]["phase"] == 1
    # consistent with the baseline's deficit (−27.9 mm): the elastic slack is uniform in the rows' scaled
    # units (N·m per |d|·weight), not in metres, so it lands near, not on, that figure (28–30 mm for N = 3–10)
    assert 0.0279 * 0.8 < optimal["diagnosis"]["shortfalls"][0]["zmp_shortfall_m"] < 0.0279 * 1.2
    assert not (out / "trajectory_optimal.npz").exists() and (out / "trajectory_baseline.npz").exists()
    assert "iter    objective" in (out / "ipopt.log").read_text()  # print_level 0 on the console, 5 in the file


# --- issue 10 ---------------------------------------------------------------------------------------------


def _no_run(monkeypatch):
    def run(*_args, **_kwargs):
        raise AssertionError("the run started")

    monkeypatch.setattr(cli, "run_experiment", run)


def _bad_folders(tmp_path: Path) -> list[Path]:
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder\n")
    named = tmp_path / "named"
    (named / "paper_baseline").parent.mkdir()
    (named / "paper_baseline").write_text("a file where the results folder goes\n")
    folders = [a_file, a_file / "below", named, Path("/proc/no_such_process/results")]
    if Path("/sys/kernel").is_dir():
        folders.append(Path("/sys/kernel/results"))
    return folders


@pytest.mark.parametrize("which", range(5))
def test_an_unusable_results_dir_exits_2_before_any_work(tmp_path, capsys, monkeypatch, which):
    folders = _bad_folders(tmp_path)
    if which >= len(folders):
        pytest.skip("no /sys here")
    _no_run(monkeypatch)
    status = cli.main(["run", str(BASELINE), "--results-dir", str(folders[which]), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == experiment.EXIT_BAD_INPUT
    assert len(err) == 1 and err[0].startswith("tripod-opt: --results-dir: ") and str(BASELINE) not in err[0], err
    assert not (tmp_path / "a_file" / "below").exists()


def test_the_results_dir_check_leaves_nothing_behind(tmp_path, monkeypatch):
    seen = []
    monkeypatch.setattr(cli, "run_experiment", lambda cfg, root, log: seen.append(sorted(tmp_path.rglob("*"))) or 0)
    assert cli.main(["run", str(BASELINE), "--results-dir", str(tmp_path / "new" / "deep"), "--quiet"]) == 0
    assert seen == [[]]  # the folders it made to try are gone again


def test_an_unreadable_config_names_its_path_once(tmp_path, capsys):
    folder = tmp_path / "adir.toml"
    folder.mkdir()
    assert cli.main(["check", str(folder)]) == experiment.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err.count(str(folder)) == 1 and "cannot read" in err, err


@pytest.mark.parametrize("name", ["..", ".", "a/b", ""])
def test_check_refuses_a_name_that_is_no_folder(tmp_path, capsys, name):
    path = _write(tmp_path, f'[experiment]\nname = "{name}"\n')
    assert cli.main(["check", str(path)]) == experiment.EXIT_BAD_INPUT
    assert ": experiment.name: " in capsys.readouterr().err


@pytest.mark.parametrize(("flags", "text", "level"), [
    ([], "", 0),  # quiet by default
    (["--verbose"], "", None),  # the package's default (5) reaches the console
    ([], "[ocp.ipopt]\nprint_level = 3\n", 3),  # the config's own choice wins
    (["--verbose"], "[ocp.ipopt]\nprint_level = 3\n", 3),
])
def test_ipopt_is_quiet_on_the_console_unless_asked(tmp_path, monkeypatch, flags, text, level):
    seen = []
    monkeypatch.setattr(cli, "run_experiment", lambda cfg, root, log: seen.append(cfg.ocp.ipopt) or 0)
    path = _write(tmp_path, '[experiment]\nname = "talk"\n' + text)
    assert cli.main(["run", str(path), "--results-dir", str(tmp_path / "results"), *flags]) == 0
    assert seen[0].get("print_level") == level


def test_a_huge_stride_is_reported_in_short_numbers(tmp_path, capsys):
    path = _write(tmp_path, "[gait]\nstride_m = 1e300\n")
    assert cli.main(["check", str(path)]) == experiment.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "1e+300" in err[0] and len(err[0]) < 300, err
    assert ": gait.stride_m: " in err[0]  # the footholds as configured are reachable; the stride moved them


def _digests(folder: Path) -> dict[str, str]:
    return {str(f.relative_to(folder)): hashlib.sha256(f.read_bytes()).hexdigest()
            for f in sorted(folder.rglob("*")) if f.is_file()}


def test_ctrl_c_during_ipopt_exits_130_and_keeps_the_previous_results(tmp_path, terminal_sigint):
    """SIGINT once IPOPT iterates: exit 130 at once, the previous results byte for byte, no staging folder."""
    path = _write(tmp_path, SMALL_OPTIMUM.replace("print_level = 0", "print_level = 0\nmax_iter = 3000"))
    previous = tmp_path / "results" / "small"
    previous.mkdir(parents=True)
    (previous / "summary.json").write_text('{"experiment": "small", "from": "the previous run"}\n')
    (previous / "report.md").write_text("# small\n")
    before = _digests(previous)
    env = {**os.environ, "PYTHONUNBUFFERED": "1",
           "PYTHONPATH": str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-m", "tripod_opt.cli", "run", str(path), "--results-dir",
                             str(tmp_path / "results")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, preexec_fn=terminal_sigint)
    seen = []
    for line in proc.stdout:
        seen.append(line)
        if "IPOPT iteration" in line:
            proc.send_signal(signal.SIGINT)
            break
    out, err = proc.communicate(timeout=120)
    log = "".join(seen) + out
    assert proc.returncode == experiment.EXIT_INTERRUPTED, (log, err)
    assert "interrupted" in err and "diagnos" not in log + err and "elastic" not in log + err
    assert _digests(previous) == before
    assert sorted(p.name for p in previous.parent.iterdir()) == ["small"]  # no staging or old folder


def test_an_iteration_cap_is_reported_as_such_and_the_next_run_starts_from_its_feasible_point(tmp_path, capsys):
    """max_iter = 5: the run says it was the iteration limit, with the objective and violation reached, and what
    the elastic problem found (the rows can hold: no diagnosis); it keeps the feasible point as start_optimal.npz,
    and a run with ocp.start = "file" on it solves the problem."""
    path = _write(tmp_path, SMALL_OPTIMUM.replace("print_level = 0", "print_level = 0\nmax_iter = 5"))
    results = tmp_path / "results"
    assert cli.main(["run", str(path), "--results-dir", str(results), "--quiet"]) == experiment.EXIT_UNSOLVED
    err = capsys.readouterr().err
    assert "iteration limit (max_iter = 5) after 5 iterations" in err and "objective" in err
    assert "the problem is feasible (the elastic problem needs no slack" in err
    assert "cannot all hold" not in err and "diagnosis" not in err
    summary = json.loads((results / "small" / "summary.json").read_text())
    optimal = summary["gaits"]["optimal"]
    assert "diagnosis" not in optimal and optimal["solver"]["outcome"] == "capped"
    assert optimal["verdict"] == "feasible" and "retry" not in optimal["recovery"]  # a user's cap is not retried
    failure = optimal["failure"]
    assert failure["outcome"] == "capped" and failure["iterations"] == 5
    assert 0 < failure["objective"] and failure["row_violation"] > 0
    assert summary["exit_status"] == experiment.EXIT_UNSOLVED
    assert "has no optimum" in (results / "small" / "report.md").read_text()
    start = results / "small" / "start_optimal.npz"
    assert f'start = "file", start_file = "{start}"' in err
    with np.load(start) as data:
        assert data["q"].shape[1] == 9 and data["t"][-1] == pytest.approx(6.0)
    again = _write(tmp_path, SMALL_OPTIMUM.replace('name = "small"', 'name = "again"').replace(
        "nodes_per_phase = 3", f'nodes_per_phase = 3\nstart = "file"\nstart_file = "{start}"'))
    # solved; at 3 nodes per phase the reach may still cross between the points (exit 4, as from the baseline)
    status = cli.main(["run", str(again), "--results-dir", str(results), "--quiet"])
    assert status in (experiment.EXIT_OK, experiment.EXIT_LIMIT_BROKEN)
    solver = json.loads((results / "again" / "summary.json").read_text())["gaits"]["optimal"]["solver"]
    assert solver["start"] == "file start_optimal.npz" and solver["outcome"] == "solved"


def test_ctrl_c_while_a_results_folder_is_swapped_in_comes_after_the_swap(tmp_path, monkeypatch, terminal_sigint):
    """SIGINT between the renames would leave neither the old nor the new folder: it is held back until the
    swap is done, then raised."""
    final = tmp_path / "results" / "exp"
    final.mkdir(parents=True)
    (final / "summary.json").write_text("old")  # the package's file: replaced, not carried over
    real_replace = os.replace
    renames = []

    def interrupted_replace(src, dst):
        real_replace(src, dst)
        renames.append(dst)
        if len(renames) == 1:  # after moving the old folder aside, before moving the new one in
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(results.os, "replace", interrupted_replace)
    with pytest.raises(KeyboardInterrupt):
        with results.staged_folder(final) as out:
            (out / "new.txt").write_text("new")
    assert len(renames) == 2
    assert sorted(p.name for p in final.iterdir()) == ["new.txt"]
    assert sorted(p.name for p in final.parent.iterdir()) == ["exp"]  # the old copy removed too


@pytest.mark.slow  # a whole run with every figure and animation drawn (about 15 s)
def test_the_command_ends_its_process_at_once_with_every_file_whole(tmp_path):
    """`cli.entry` (the `tripod-opt` command) skips the interpreter's teardown after `run`: the exit status, the
    progress lines (piped, so block-buffered) and every file must still be complete, ipopt.log to its last line
    and each figure (drawn partly in forked children) to its PNG end chunk."""
    path = _write(tmp_path, SMALL_OPTIMUM.replace("figures = false\n", ""))
    env = {**os.environ, "PYTHONPATH": str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    env.pop("PYTHONUNBUFFERED", None)  # a pipe is then block-buffered, as for any user's `| tee`
    done = subprocess.run([sys.executable, "-m", "tripod_opt.cli", "run", str(path), "--results-dir",
                           str(tmp_path / "results")], capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode in (0, 4), done.stderr
    assert done.stdout.rstrip().splitlines()[-1].endswith(f"results in {tmp_path / 'results' / 'small'}/")
    out = tmp_path / "results" / "small"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["exit_status"] == done.returncode
    assert (out / "ipopt.log").read_text().rstrip().endswith("EXIT: Optimal Solution Found.")
    assert (out / "run.log").read_text().rstrip().endswith(f"results in {out}/")
    pngs = {p.stem: p.read_bytes() for p in out.glob("*.png")}
    assert set(FIGURES) <= set(pngs), sorted(pngs)
    assert all(data.startswith(PNG_START) and data.endswith(PNG_END) for data in pngs.values())
    bad = subprocess.run([sys.executable, "-m", "tripod_opt.cli", "check", str(_write(tmp_path, "[gait]\nx = 1\n"))],
                         capture_output=True, text=True, env=env, timeout=600)
    assert bad.returncode == 2 and "gait.x" in bad.stderr
