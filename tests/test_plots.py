"""Figures and animation: every file is written, valid and non-trivial; the drawing geometry is the kinematics.

Runs on the paper's baseline alone and on the baseline plus a stand-in
"optimal" gait (a baseline with blend fraction 0.4 on a schedule with transfer
phases, so its phase indices differ from the baseline's).
"""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from tripod_opt.analysis.metrics import analyse_gait
from tripod_opt.config.sections import Config, GaitConfig, PhaseConfig
from tripod_opt.model.kinematics import foot_position, hip_position
from tripod_opt.model.robot import joint_rows, load_robot
from tripod_opt.motion.baseline import baseline_trajectory
from tripod_opt.motion.gait import build_gait
from tripod_opt.outputs.animation import frame_indices, write_animation
from tripod_opt.outputs.plots import stick_figure, write_figures

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
FIGURES = (
    "fig3_decomposition.png", "fig4_phase2_torques.png", "fig5_phase3_torques.png", "torques_cycle.png",
    "zmp.png", "contact_forces.png", "paths.png", "gait_strip.png", "torque_bars.png",
)
TRANSFER_SCHEDULE = (PhaseConfig(1, 1.8), PhaseConfig(0, 0.4), PhaseConfig(2, 1.8), PhaseConfig(0, 0.4),
                     PhaseConfig(3, 1.6))


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def runs(robot):
    cfg = Config()
    gait = build_gait(cfg.gait)
    base = analyse_gait(robot, "baseline", baseline_trajectory(robot, gait, cfg.robot.knee_branch, dt_s=0.02))
    other = build_gait(GaitConfig(phases=TRANSFER_SCHEDULE))
    fake = baseline_trajectory(robot, other, cfg.robot.knee_branch, blend_fraction=0.4, dt_s=0.02)
    return {"baseline": (gait, base), "optimal": (other, analyse_gait(robot, "optimal", fake))}


@pytest.mark.parametrize("gaits", [("baseline",), ("baseline", "optimal")], ids=["baseline-only", "both"])
def test_write_figures(tmp_path, robot, runs, gaits):
    selected = {name: runs[name] for name in gaits}
    written = write_figures(tmp_path, robot, selected, zmp_margin_m=0.005)
    assert [p.name for p in written] == list(FIGURES)
    for path in written:
        assert path.parent == tmp_path and path.is_file()
        assert path.read_bytes()[:8] == PNG_MAGIC, path.name
        assert path.stat().st_size > 20_000, path.name
        with Image.open(path) as image:
            assert min(image.size) > 300, path.name
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(FIGURES)  # no temporary files left behind


@pytest.mark.parametrize("name", ["baseline", "optimal"])
def test_write_animation(tmp_path, robot, runs, name):
    gait, analysis = runs[name]
    path = write_animation(tmp_path / f"{name}.gif", robot, gait, analysis, fps=3)
    assert path.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    assert 10_000 < path.stat().st_size < 3_000_000
    with Image.open(path) as image:
        assert image.n_frames > 10
    assert [p.name for p in tmp_path.iterdir()] == [f"{name}.gif"]


def test_frame_indices_cover_the_cycle():
    t = np.arange(601) * 0.01
    frames = frame_indices(t, fps=20, max_frames=120)
    assert frames[0] == 0 and frames[-1] == t.size - 1
    assert 100 <= frames.size <= 120 and np.all(np.diff(frames) > 0)


def test_stick_figure_matches_kinematics(robot, runs):
    """Drawn hips, knees, feet = eq. (1) and Pinocchio FK; the trunk is the triangle with the hips at mid-edges."""
    rng = np.random.default_rng(3)
    _gait, analysis = runs["baseline"]
    samples = [analysis.traj.q[k] for k in (0, 57, 150, 299)]
    samples += [np.concatenate([rng.uniform(-0.05, 0.05, 2), rng.uniform(-0.6, 0.6, 1), rng.uniform(-1.5, 1.5, 6)])
                for _ in range(5)]
    side = None
    for q in samples:
        fig = stick_figure(robot, q)
        pose = q[:3]
        for i, leg in enumerate(robot.legs):
            q_leg = q[joint_rows(i + 1)]
            np.testing.assert_allclose(fig.hips_m[i], hip_position(leg, pose), atol=1e-12)
            np.testing.assert_allclose(fig.feet_m[i], foot_position(leg, pose, q_leg), atol=1e-12)
            assert np.linalg.norm(fig.knees_m[i] - fig.hips_m[i]) == pytest.approx(leg.thigh_m, abs=1e-12)
            assert np.linalg.norm(fig.feet_m[i] - fig.knees_m[i]) == pytest.approx(leg.shank_m, abs=1e-12)
            # vertices at 2r from the centre, at θ_b + θ1ⁱ + 60°
            r = leg.hip_radius_m
            vertex = pose[:2] + 2 * r * np.array([np.cos(pose[2] + leg.hip_angle_rad + np.pi / 3),
                                                   np.sin(pose[2] + leg.hip_angle_rad + np.pi / 3)])
            assert np.min(np.linalg.norm(fig.trunk_m - vertex, axis=1)) < 1e-12
        edges = np.linalg.norm(fig.trunk_m - np.roll(fig.trunk_m, -1, axis=0), axis=1)
        np.testing.assert_allclose(edges, edges[0], rtol=1e-12)  # equilateral
        side = edges[0]
        midpoints = 0.5 * (fig.trunk_m + np.roll(fig.trunk_m, -1, axis=0))
        for hip in fig.hips_m:
            assert np.min(np.linalg.norm(midpoints - hip, axis=1)) < 1e-12
    assert side == pytest.approx(2 * np.sqrt(3) * robot.legs[0].hip_radius_m)  # a = 2√3 r
    for k in (0, 150, 299):  # and Pinocchio's frame placements of the feet
        np.testing.assert_allclose(stick_figure(robot, analysis.traj.q[k]).feet_m,
                                   analysis.torques.foot_positions_m[k], atol=1e-9)
