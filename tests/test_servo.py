"""Servo sizing against hand-computed operating points, and the armature (reflected rotor inertia) option."""

from __future__ import annotations

from types import SimpleNamespace

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from tripod_opt.analysis.dynamics import analyse_torques
from tripod_opt.analysis.servo import available_torque_Nm, servo_spec, size_joints
from tripod_opt.config.errors import ConfigError
from tripod_opt.config.hardware_sections import ServoConfig
from tripod_opt.config.load import parse_config
from tripod_opt.model.robot import BASE_DOF, load_robot
from tripod_opt.ocp.bridge import PinocchioBridge
from tripod_opt.outputs.servo_figure import envelope_vertices, plot_servo

ROBOT = load_robot()


def test_available_torque_follows_the_line_when_motoring_and_stall_when_braking():
    stall, no_load = 0.2, 10.0
    omega = np.array([0.0, 5.0, -5.0, 5.0, -5.0, 12.0])
    tau = np.array([0.1, 0.1, -0.1, -0.1, 0.1, 0.1])  # at rest, motoring +, motoring −, braking, braking, too fast
    expected = [0.2, 0.1, 0.1, 0.2, 0.2, 0.0]
    np.testing.assert_allclose(available_torque_Nm(stall, no_load, omega, tau), expected)


def _fake_analysis(t, omega, tau):
    """The parts of a GaitAnalysis that servo sizing reads: t, joint speeds (after the base), torques."""
    v = np.zeros((t.size, 9))
    v[:, BASE_DOF:] = omega
    return SimpleNamespace(traj=SimpleNamespace(t=t, v=v), torques=SimpleNamespace(tau=tau))


def test_joint_margins_and_verdicts_by_hand():
    t = np.linspace(0.0, 1.0, 101)
    omega = np.zeros((t.size, 6))
    tau = np.zeros((t.size, 6))
    omega[:, 0], tau[:, 0] = 4.0, 0.05  # motoring at 4 rad/s: line 0.18 (1 − 0.4) = 0.108, margin 0.058
    omega[:, 1], tau[:, 1] = 4.0, 0.12  # same speed, 0.12 N m: beyond the line by 0.012
    omega[:, 2], tau[:, 2] = 4.0, -0.1  # braking: allowed up to stall, margin 0.08
    omega[:, 3], tau[:, 3] = 11.0, 0.0  # faster than no-load
    tau[:, 4] = 0.17 * np.sin(2 * np.pi * t)  # inside the line, but RMS 0.17/√2 against a rating of 0.11
    spec = servo_spec(ServoConfig(stall_torque_Nm=0.18, no_load_speed_rad_s=10.0, rated_torque_Nm=0.11), ROBOT)
    sizing = size_joints(spec, _fake_analysis(t, omega, tau))
    assert sizing[0].passes and sizing[0].torque_margin_Nm == pytest.approx(0.058)
    assert not sizing[1].passes and sizing[1].torque_margin_Nm == pytest.approx(-0.012)
    assert sizing[2].passes and sizing[2].torque_margin_Nm == pytest.approx(0.08)
    assert not sizing[3].passes and sizing[3].speed_margin_rad_s == pytest.approx(-1.0)
    assert sizing[4].rms_torque_Nm == pytest.approx(0.17 / np.sqrt(2), rel=1e-3)
    assert sizing[4].torque_margin_Nm > 0 and sizing[4].speed_margin_rad_s > 0
    assert not sizing[4].passes and sizing[4].rms_margin_Nm == pytest.approx(0.11 - 0.17 / np.sqrt(2), rel=1e-3)
    assert sizing[5].passes and sizing[5].peak_power_W == 0.0
    assert sizing[0].peak_power_W == pytest.approx(0.2)
    assert sizing[0].required_stall_Nm == pytest.approx(0.05 / 0.6)  # the line through (4 rad/s, 0.05 N m)
    assert sizing[1].required_stall_Nm == pytest.approx(0.2) and sizing[1].required_stall_Nm > 0.18
    assert sizing[2].required_stall_Nm == pytest.approx(0.1)  # braking: the current limit only
    assert sizing[5].required_stall_Nm == 0.0


def test_zero_spec_means_the_urdf_limits():
    spec = servo_spec(ServoConfig(), ROBOT)
    np.testing.assert_array_equal(spec.stall_torque_Nm, ROBOT.tau_max)
    np.testing.assert_array_equal(spec.no_load_speed_rad_s, ROBOT.v_max)
    assert spec.rated_torque_Nm is None


def test_bad_servo_values_name_the_field():
    with pytest.raises(ConfigError) as err:
        parse_config({"servo": {"stall_torque_Nm": -1.0}})
    assert err.value.field == "servo.stall_torque_Nm"
    with pytest.raises(ConfigError) as err:
        parse_config({"robot": {"armature_kgm2": -1e-6}})
    assert err.value.field == "robot.armature_kgm2"


def test_servo_figure_is_written(tmp_path):
    t = np.linspace(0.0, 1.0, 11)
    analysis = _fake_analysis(t, np.ones((11, 6)), np.full((11, 6), 0.01))
    spec = servo_spec(ServoConfig(), ROBOT)
    path = plot_servo(tmp_path / "servo.png", spec, {"baseline": (analysis, size_joints(spec, analysis))})
    assert path.stat().st_size > 0
    env = envelope_vertices(0.18, 10.0)
    assert env[:, 0].max() == 10.0 and env[:, 1].max() == 0.18


# --- armature --------------------------------------------------------------------------------------------------


def test_armature_adds_to_the_joint_diagonal_of_the_mass_matrix_only():
    j = 2e-5
    plain, geared = load_robot(), load_robot(armature_kgm2=j)
    q = pin.neutral(plain.model)
    q[BASE_DOF:] = [0.3, -0.8, 0.2, 1.1, -0.4, 0.9]
    m0 = pin.crba(plain.model, plain.model.createData(), q)
    m1 = pin.crba(geared.model, geared.model.createData(), q)
    np.testing.assert_allclose(m1 - m0, np.diag([0.0] * BASE_DOF + [j] * 6), atol=1e-15)


def test_bridge_and_analysis_see_the_same_armature():
    """The bridge's τ and its Jacobian ∂τ/∂a (the derivative model is a copy) include the rotor inertia."""
    j = 2e-5
    geared = load_robot(armature_kgm2=j)
    bridge = PinocchioBridge(geared)  # raises if its split-base copy has other dynamics
    rng = np.random.default_rng(3)
    q, v, a = (rng.uniform(-1, 1, (9, 1)) for _ in range(3))
    f = np.zeros((6, 1))
    sym = ca.MX.sym("a", 9, 1)
    fn = bridge.inverse_dynamics(1)
    tau = np.array(fn(q, v, a, f)).ravel()
    np.testing.assert_allclose(tau, pin.rnea(geared.model, geared.model.createData(), q[:, 0], v[:, 0], a[:, 0]),
                               atol=1e-12)
    jac = np.array(ca.Function("j", [sym], [ca.jacobian(fn(q, v, sym, f), sym)])(a))
    np.testing.assert_allclose(jac, pin.crba(geared.model, geared.model.createData(), q[:, 0]), atol=1e-10)
    traj = SimpleNamespace(t=np.zeros(1), q=q.T, v=v.T, a=a.T, swing_leg=np.array([1]),
                           footholds=np.zeros((1, 3, 2)), stance=np.array([[False, True, True]]))
    analysis = analyse_torques(geared, traj)
    parts = analysis.tau_M + analysis.tau_H + analysis.tau_G + analysis.tau_R
    np.testing.assert_allclose(parts, analysis.tau, atol=1e-12)
