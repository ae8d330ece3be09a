"""The forward-simulation figure: written whole, from a coarse simulation of the baseline."""

from __future__ import annotations

import numpy as np

from tripod_opt.checks.simulate import simulate_gait
from tripod_opt.config.load import parse_config
from tripod_opt.model.robot import load_robot
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.motion.gait import build_gait
from tripod_opt.outputs.simulation_figure import plot_simulation

ROBOT = load_robot()
CFG = parse_config({})
GAIT = build_gait(CFG.gait)


def baseline_fn(t: np.ndarray):
    return baseline_trajectory(ROBOT, GAIT, CFG.robot.knee_branch, CFG.baseline.blend_fraction, t=t)


def test_figure_is_written_atomically(tmp_path):
    result = simulate_gait(ROBOT, GAIT, baseline_fn, dt_s=0.02, restart_s=0.1)
    path = plot_simulation(tmp_path / "simulation.png", result, baseline_fn(np.linspace(0.0, 6.0, 301)))
    assert path.is_file() and path.stat().st_size > 20_000
    assert not list(tmp_path.glob(".*tmp*"))
