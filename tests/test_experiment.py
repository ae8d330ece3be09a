"""A whole optimal run: the same config gives the same summary.json, except for timings."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from tripod_opt import cli
from tripod_opt.config.load import parse_config
from tripod_opt.experiment import EXIT_LIMIT_BROKEN, EXIT_OK, drawing_jobs, prepare
from tripod_opt.model.robot import DEFAULT_URDF
from tripod_opt.ocp import cache
from tripod_opt.ocp.problem import SUCCESS, GaitOcp
from tripod_opt.outputs.servo_commands import read_csv

PHASES = [{"swing_leg": 0, "duration_s": 0.3}, {"swing_leg": 1, "duration_s": 1.7},
          {"swing_leg": 0, "duration_s": 0.3}, {"swing_leg": 2, "duration_s": 1.7},
          {"swing_leg": 0, "duration_s": 0.3}, {"swing_leg": 3, "duration_s": 1.7}]

SMALL = """
[experiment]
name = "small"
gaits = ["baseline", "optimal"]

[gait]
phases = [
  { swing_leg = 0, duration_s = 0.3 }, { swing_leg = 1, duration_s = 1.7 },
  { swing_leg = 0, duration_s = 0.3 }, { swing_leg = 2, duration_s = 1.7 },
  { swing_leg = 0, duration_s = 0.3 }, { swing_leg = 3, duration_s = 1.7 },
]

[stability]
zmp_margin_m = 0.005

[output]
animation = false
figures = false
replay = false
simulation_dt_s = 0.005

[ocp]
nodes_per_phase = 3

[ocp.trunk]
mode = "free"

[ocp.ipopt]
print_level = 0
"""


# No figures in these runs: a run's dozen PNGs cost about 15 s of drawing, four times the rest of a small run, and
# no test here looks at them. They are drawn and checked in tests/test_plots.py and, in a whole run, by
# tests/test_cli.py::test_the_command_ends_its_process_at_once_with_every_file_whole.
SMALL_NO_SIMULATION = SMALL.replace('animation = false', 'animation = false\nsimulate = false')


# a large grid's build takes minutes: every stage logs when it is done, so the log shows it moving
BUILD_STAGES = ["initial guess", "4 channels", "the motion and the forces at the points",
                "27 row blocks of 8 families", "objective", "lifted route: the point vectors' affine map z = Bx + b",
                "lifted route: the stance IK functions", "lifted route: f, g and their first derivatives",
                "lifted route: the Lagrangian's second derivatives in the point variables",
                "lifted route: the plan of ∂g/∂x", "lifted route: the plan of ∇²L",
                "objective scaled at the initial guess"]


def _without_timings(value):
    if isinstance(value, dict):
        return {k: _without_timings(v) for k, v in value.items()
                if not (k.endswith("time_s") or k == "seconds" or k == "config")}
    if isinstance(value, list):
        return [_without_timings(v) for v in value]
    return value


def test_same_config_same_summary(tmp_path, capsys):
    """N = 3 is coarse: between the constraint points the ZMP comes 0.18 mm inside the 5 mm margin (and leg 3
    0.02 mm beyond its reach); with the re-solves off the run is written, flagged, and exits with
    EXIT_LIMIT_BROKEN."""
    path = tmp_path / "small.toml"
    path.write_text(SMALL.replace("nodes_per_phase = 3\n", "nodes_per_phase = 3\nlimit_resolves = 0\n"))
    cache.clear()  # the first run builds its NLP (and logs the build), the second reuses it
    summaries = []
    for run in ("a", "b"):
        results = tmp_path / run
        assert cli.main(["run", str(path), "--results-dir", str(results), "--quiet"]) == EXIT_LIMIT_BROKEN
        summaries.append(json.loads((results / "small" / "summary.json").read_text()))
        err = capsys.readouterr().err
        assert "configured limits broken" in err and "zmp_margin on the output grid" in err
        assert "mm against 5 mm required" in err
        assert "**Configured limits broken** (exit status 4)" in (results / "small" / "report.md").read_text()
        build = [line.split("] ", 1)[1] for line in (results / "small" / "run.log").read_text().splitlines()
                 if "] OCP: " in line]
        if run == "a":  # the second run reuses the NLP built in this process (ocp/cache.py): no build
            assert len(build) == len(BUILD_STAGES), build
            assert all(line.startswith(f"OCP: {stage}") for line, stage in zip(build, BUILD_STAGES)), build
            assert all(line.endswith(" s)") for line in build)  # every stage with its seconds
        # the optimum's commands are its own motion at k · 20 ms: every other 10 ms sample of its trajectory file
        t, rad, _, _ = read_csv(results / "small" / "commands_optimal.csv")
        planned = np.load(results / "small" / "trajectory_optimal.npz")
        assert np.abs(rad - planned["q"][: 2 * t.size : 2, 3:]).max() < 1e-9
        assert not list((results / "small").glob("replay_*"))  # output.replay = false
    first, second = (_without_timings(s) for s in summaries)
    limits = first["gaits"]["optimal"]["limits"]
    assert not limits["held"] and "zmp_margin (output grid)" in limits["broken"]
    output_zmp = next(c for c in limits["checks"] if c["limit"] == "zmp_margin" and c["grid"] == "output")
    # the output grid's margin is the one summary.json reports per phase, in mm beside the required 5 mm
    margins = [m for m in first["gaits"]["optimal"]["zmp_min_margin_m"].values() if m is not None]
    assert output_zmp["reached"] == pytest.approx(min(margins) * 1e3, abs=1e-9)
    assert output_zmp["reached"] < output_zmp["required"] == 5.0
    assert first["exit_status"] == EXIT_LIMIT_BROKEN
    assert first["gaits"]["optimal"]["solver"]["outcome"] == "solved"
    assert "forward_simulation" in first["gaits"]["optimal"] and "verification" in first["gaits"]["optimal"]
    assert first == second
    # open loop, the phases on one upper and one lower foot diverge (measured rates ~47 /s); reported, not raised
    open_loop = first["gaits"]["optimal"]["forward_simulation"]["open_loop"]["phases"]
    assert any(p["diverged_at_s"] is not None for p in open_loop.values())
    restarted = first["gaits"]["optimal"]["forward_simulation"]["restart_every_0.1s"]["phases"]
    assert all(p["diverged_at_s"] is None for p in restarted.values())


@pytest.fixture(scope="module")
def resolved_run(tmp_path_factory) -> tuple[int, Path]:
    """The small run without simulation or figures, `ocp.limit_resolves` at its default: its exit status and
    folder (read by two tests, run once)."""
    folder = tmp_path_factory.mktemp("resolved")
    path = folder / "small.toml"
    path.write_text(SMALL_NO_SIMULATION)
    return cli.main(["run", str(path), "--results-dir", str(folder), "--quiet"]), folder / "small"


def test_a_margin_broken_between_the_points_is_re_solved_until_it_holds(resolved_run):
    """The same coarse run with `ocp.limit_resolves` at its default: the ZMP rows move in by twice the
    shortfall and the warm-started re-solve holds the configured 5 mm on both grids; each round is recorded.
    (Leg 3's reach, 0.01 mm past its annulus between these few points, is still reported.)"""
    _, out = resolved_run
    optimal = json.loads((out / "summary.json").read_text())["gaits"]["optimal"]
    rounds = optimal["limit_resolves"]
    assert 1 <= len(rounds) <= 3 and all(r["status"] in SUCCESS for r in rounds)
    first = rounds[0]
    assert first["moved_in"]["zmp_margin"] == pytest.approx(2 * first["shortfalls"]["zmp_margin"])
    assert "zmp_margin (output grid)" not in optimal["limits"]["broken"]
    zmp = [c for c in optimal["limits"]["checks"] if c["limit"] == "zmp_margin"]
    assert {c["grid"] for c in zmp} == {"fine", "output"}
    assert all(c["reached"] >= c["required"] - 1e-3 for c in zmp)  # mm: within the 1 µm tolerance
    margins = [m for m in optimal["zmp_min_margin_m"].values() if m is not None]
    assert min(margins) >= 0.005 - 1e-6


def test_ctrl_c_in_a_solve_raises_at_once_and_restores_the_handler(terminal_sigint):
    """SIGINT inside IPOPT's iterations: the solve raises KeyboardInterrupt (not a failed result), no further
    iteration runs, Python's handler is back afterwards and the same problem solves again."""
    cfg = parse_config({"gait": {"phases": PHASES},
                        "ocp": {"nodes_per_phase": 3, "trunk": {"mode": "free"}, "ipopt": {"print_level": 0}}})
    prep = prepare(cfg)
    ocp = GaitOcp(prep.robot, prep.gait, cfg)
    seen = []

    def interrupt_at_2(it) -> None:
        seen.append(it.number)
        if it.number == 2:
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        ocp.solve(progress=interrupt_at_2)
    assert seen == [0, 1, 2]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert ocp.solve(progress=seen.append).success


def _run_with_urdf_limit(tmp_path, limit: str, changed: str) -> tuple[int, dict]:
    """The small experiment (no simulation) on a copy of the robot's URDF whose six joints have `limit` replaced by
    `changed`: the run's exit status and the optimum's summary.json entry."""
    urdf = DEFAULT_URDF.read_text().replace(limit, changed)
    assert urdf.count(changed) == 6
    (tmp_path / "changed.urdf").write_text(urdf)
    path = tmp_path / "small.toml"
    path.write_text(SMALL_NO_SIMULATION.replace("[gait]", '[robot]\nurdf = "changed.urdf"\n\n[gait]'))
    status = cli.main(["run", str(path), "--results-dir", str(tmp_path), "--quiet"])
    return status, json.loads((tmp_path / "small" / "summary.json").read_text())["gaits"]["optimal"]


def test_a_screened_limit_that_binds_is_put_back_and_held(tmp_path):
    """`ocp.limit_rows = "screened"` (the default) leaves the velocity and torque rows out of the NLP. With the
    URDF's joint speed limit cut from 10.47 to 1.5 rad/s the screened optimum crosses it (its swings reach about
    2.9 rad/s); the run must notice, rebuild the NLP with the velocity rows, and end with the limit held."""
    status, optimal = _run_with_urdf_limit(tmp_path, 'velocity="10.47"', 'velocity="1.5"')
    assert status in (0, EXIT_LIMIT_BROKEN)
    assert optimal["solver"]["screened"] == ["velocity_limits", "torque_limits"]
    record = optimal["unscreened"]
    assert record["crossed"]["velocity_limits"] > 0 and record["status"] in SUCCESS
    velocity = [c for c in optimal["limits"]["checks"] if c["limit"] == "velocity_limits"]
    assert {c["grid"] for c in velocity} == {"fine", "output"}
    assert not any("velocity_limits" in broken for broken in optimal["limits"]["broken"])
    log = (tmp_path / "small" / "run.log").read_text()
    assert "screened limits crossed (velocity_limits by" in log


@pytest.mark.slow  # a whole run, its fallback solve with every row and the elastic diagnosis (about 9 s)
def test_a_screened_limit_that_cannot_hold_is_diagnosed(tmp_path):
    """With the URDF's effort limit cut from 0.18 to 0.012 N·m (the headline optimum peaks at 27.7 mN·m) the
    screened solve succeeds and crosses it, and the problem with every row cannot hold: the run ends as an
    infeasible one does (exit 1, the elastic problem's verdict and its diagnosis naming the torque limits), not
    with the screened optimum."""
    status, optimal = _run_with_urdf_limit(tmp_path, 'effort="0.18"', 'effort="0.012"')
    assert status == 1
    assert optimal["unscreened"]["crossed"]["torque_limits"] > 0
    assert optimal["verdict"] == "infeasible"
    assert optimal["unscreened"]["recovery"]["decision"]["verdict"] == "infeasible"
    assert "torque_limits" in {s["family"] for s in optimal["diagnosis"]["shortfalls"]}


def test_a_coarse_start_solves_the_coarse_grid_first_and_records_it(tmp_path):
    """`ocp.start = "coarse"`: the N = 3 problem from the baseline, then N = 4 from its optimum."""
    path = tmp_path / "small.toml"
    path.write_text(SMALL_NO_SIMULATION.replace(
        "nodes_per_phase = 3\n", 'nodes_per_phase = 4\nstart = "coarse"\ncoarse_nodes_per_phase = 3\n'))
    cli.main(["run", str(path), "--results-dir", str(tmp_path), "--quiet"])
    optimal = json.loads((tmp_path / "small" / "summary.json").read_text())["gaits"]["optimal"]
    coarse = optimal["coarse_start"]
    assert coarse["nodes_per_phase"] == 3 and coarse["success"] and coarse["iterations"] > 0
    assert optimal["solver"]["start"] == "coarse-to-fine (from N = 3)"
    assert optimal["solver"]["outcome"] == "solved"
    log = (tmp_path / "small" / "run.log").read_text()
    assert f"coarse grid: {coarse['status']} after {coarse['iterations']} iterations" in log and "coarse OCP: " in log


def test_a_run_without_figures_writes_every_number_and_no_picture(resolved_run):
    """`output.figures = false` (with no GIF): the same summary, report, trajectories and logs, no PNG, and a log
    line that says why; with figures on (tests/test_cli.py::test_the_command_ends_its_process_at_once_with_every_
    file_whole) the PNGs are written."""
    status, out = resolved_run
    assert status in (EXIT_OK, EXIT_LIMIT_BROKEN)
    names = {p.name for p in out.iterdir()}
    assert {"summary.json", "report.md", "run.log", "ipopt.log", "trajectory_baseline.npz",
            "trajectory_optimal.npz"} <= names
    assert not any(name.endswith((".png", ".gif")) for name in names), names
    log = (out / "run.log").read_text()
    assert "no figures: output.figures and output.animation are false" in log and "writing " not in log
    assert json.loads((out / "summary.json").read_text())["exit_status"] == status


@pytest.mark.parametrize("figures,animation", [(True, True), (True, False), (False, True), (False, False)])
def test_the_drawing_jobs_follow_the_two_output_switches(tmp_path, figures, animation):
    """`drawing_jobs` only lists what to draw (nothing is drawn here): a GIF per gait with `output.animation`,
    the PNGs (the module figures, the grip and servo figures) with `output.figures`."""
    cfg = parse_config({"output": {"figures": figures, "animation": animation}})
    runs = {"baseline": ("gait", "analysis"), "optimal": ("gait", "analysis")}
    gif_jobs, png_jobs = drawing_jobs(tmp_path, cfg, "robot", runs, None, {}, "servo",
                                      {"baseline": ("analysis", "joints")})
    gifs = [job.args[0].name for job in gif_jobs]
    assert gifs == (["gait_baseline.gif", "gait_optimal.gif"] if animation else [])
    assert all(job.func.__name__ == "write_animation" for job in gif_jobs)
    pngs = [job.func.__name__ for job in png_jobs]
    assert "write_animation" not in pngs
    assert ("fig3_decomposition" in pngs and "write_grip_figures" in pngs and "plot_servo" in pngs) == figures
    assert (len(pngs) > 0) == figures


# horn offsets at the middle of the baseline's joint ranges and a ±0.47 rad range (±300 µs): the baseline fits, an
# optimum that swings its joints over a radian does not
NARROW_SERVO = """
[servo]
horn_offset_rad = [1.03, -1.503, -1.016, 1.662, -0.509, 1.019]
pulse_range_us = [1200.0, 1800.0]
"""


def test_an_optimum_the_servos_cannot_follow_exits_4_without_its_command_files(tmp_path, capsys):
    """N = 4 holds every configured limit (exit 0 with the default calibration); with the narrow servo range the
    run is written with the baseline's commands (its own 10 ms samples at every other row) and the replays of
    both gaits, but not the optimum's commands: exit 4, the joint and the time on stderr, in report.md and in
    summary.json. The reach, which no re-solve moves in, keeps a 50 µm buffer at the points: with the default
    10 µm it held between them by 1.5 µm only, so another local optimum could have broken it and made the exit
    status 4 for a reason other than the servos."""
    path = tmp_path / "small.toml"
    path.write_text(SMALL_NO_SIMULATION.replace("nodes_per_phase = 3", "nodes_per_phase = 4\nreach_buffer_m = 5e-5")
                    .replace("replay = false\n", "") + NARROW_SERVO)
    assert cli.main(["run", str(path), "--results-dir", str(tmp_path), "--quiet"]) == EXIT_LIMIT_BROKEN
    folder = tmp_path / "small"
    summary = json.loads((folder / "summary.json").read_text())
    optimal = summary["gaits"]["optimal"]
    assert optimal["limits"]["held"] and summary["exit_status"] == EXIT_LIMIT_BROKEN  # the servos alone
    assert not optimal["commands"]["written"]
    assert not (folder / "commands_optimal.csv").exists() and not (folder / "gait_optimal.h").exists()
    assert (folder / "gait_baseline.h").is_file()
    worst = optimal["commands"]["out_of_range"][0]
    assert worst["joint"] in ("hip_1", "knee_1", "hip_2", "knee_2", "hip_3", "knee_3")
    assert not 1200 <= worst["pulse_us"] <= 1800
    line = f"{worst['joint']} at t = {worst['time_s']:.3f} s"
    assert line in capsys.readouterr().err and line in (folder / "report.md").read_text()
    assert "Servo commands not written" in (folder / "report.md").read_text()
    t, rad, _, pulse = read_csv(folder / "commands_baseline.csv")
    planned = np.load(folder / "trajectory_baseline.npz")
    assert np.abs(rad - planned["q"][: 2 * t.size : 2, 3:]).max() < 1e-9 and pulse.min() >= 1200
    assert summary["gaits"]["baseline"]["commands"]["written"]
    for name in ("baseline", "optimal"):
        assert "MeshCat.Viewer" in (folder / f"replay_{name}.html").read_text()


def test_a_free_schedule_run_reports_its_choice_and_runs_everything_on_it(tmp_path):
    """Durations and footholds free: summary.json and report.md give the chosen schedule beside the configured one
    with the bounds it reached; the trajectory file, the verification and the servo commands are on the chosen
    schedule (its phases switch where it chose), and the fixed re-solve keeps the free optimum's ∫Στ²."""
    path = tmp_path / "small.toml"
    path.write_text(SMALL_NO_SIMULATION.replace('mode = "free"\n', 'mode = "free"\n\n[ocp.timing]\nfree = true\n\n'
                                                 '[ocp.footholds]\nfree = true\n'))
    status = cli.main(["run", str(path), "--results-dir", str(tmp_path / "results"), "--quiet"])
    assert status in (EXIT_OK, EXIT_LIMIT_BROKEN)  # 3 nodes per phase: a limit may cross between the points
    folder = tmp_path / "results" / "small"
    optimal = json.loads((folder / "summary.json").read_text())["gaits"]["optimal"]
    schedule = optimal["schedule"]
    assert schedule["nominal_durations_s"] == [p["duration_s"] for p in PHASES]
    assert sum(schedule["chosen_durations_s"]) == pytest.approx(6.0, abs=1e-9)
    assert schedule["chosen_durations_s"] != pytest.approx(schedule["nominal_durations_s"], abs=1e-3)
    free, fixed = schedule["free_solve"]["cost_terms"]["tau_sq"], schedule["fixed_solve"]["cost_terms"]["tau_sq"]
    assert fixed == pytest.approx(free, rel=1e-3) and optimal["tau_sq_integral_N2m2s"] < 0.9 * 1.77e-3
    with np.load(folder / "trajectory_optimal.npz") as data:
        starts = np.cumsum([0.0, *schedule["chosen_durations_s"][:-1]])
        first = [float(data["t"][np.argmax(data["phase"] == k)]) for k in range(6)]
        np.testing.assert_allclose(first, starts, atol=0.0101)  # the output grid's 10 ms
        np.testing.assert_allclose(data["footholds"][0], schedule["chosen_footholds_m"], atol=1e-12)
    assert "Schedule chosen by the optimiser" in (folder / "report.md").read_text()
    times = read_csv(folder / "commands_optimal.csv")[0]
    assert times[-1] < sum(schedule["chosen_durations_s"]) <= times[-1] + 0.02 + 1e-9
