"""The grip constraint family of the gait OCP (ocp/constraints.py `Grip`), on small grids.

The family imposes the grip analysis's rows (analysis/grip/contact.py: `contact_rows`, `wrench_balance_rows`)
with the OCP's contact forces as the shear and per-foot auxiliary variables (f_n, m_x, m_y). The
tests check it against the analysis: the balance rows against Pinocchio's gravito-inertial wrench,
the contact rows against the least-adhesion LP, the solved gait against the LP at its own
constraint points and on the fine grid, and an infeasible pad against the static moment h W.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from problems import ROBOT, _indices, block_values, config, cubic_swing_x, point_forces, point_trajectory
from tripod_opt import cli, experiment
from tripod_opt.analysis.grip.contact import F_N, M_PAD, contact_rows
from tripod_opt.analysis.grip.lp import GripSample, least_adhesion
from tripod_opt.analysis.grip.summary import POINT_FEET_STATEMENT
from tripod_opt.analysis.grip.wrench import gravito_inertial_wrench
from tripod_opt.checks.diagnose import diagnose
from tripod_opt.checks.verify import verify_solution
from tripod_opt.motion.gait import build_gait
from tripod_opt.ocp.constraints import CATALOGUE, Grip
from tripod_opt.ocp.problem import GaitOcp

H, W = ROBOT.body_height_m, ROBOT.weight_N
RADIUS = 0.01
C16 = math.cos(math.pi / 16)
REST_NEED_N = H * W / (2 * RADIUS * C16)  # two pads on a horizontal support line, robot at rest (docs/grip.md)


def grip_ocp(adhesion_N: float, trunk: str = "free", constraints: dict | None = None) -> GaitOcp:
    """The paper's schedule, 3 nodes per phase, grip on with a Ø 20 mm pad and μ = 0.5."""
    cfg = config(nodes=3, trunk=trunk, constraints={"grip": True, **(constraints or {})})
    cfg = dataclasses.replace(cfg, grip=dataclasses.replace(cfg.grip, radius_m=RADIUS, adhesion_N=adhesion_N,
                                                            friction_mu=0.5))
    return GaitOcp(ROBOT, build_gait(cfg.gait), cfg)


def aux_indices(ocp: GaitOcp, leg: int) -> np.ndarray:
    """(3, M) indices in x of foot `leg`'s (f_n, m_x, m_y); −1 where the foot swings."""
    family = next(f for f in ocp.families if f.name == "grip")
    aux = ocp.points.aux[f"grip_foot{leg}"]
    scales = next(a.scale for a in family.auxiliaries(ocp.points) if a.name == f"grip_foot{leg}")
    return np.vstack([_indices(ocp, aux[r, :], scales[r]) for r in range(3)])


def point_samples(ocp: GaitOcp, x: np.ndarray) -> tuple[list[np.ndarray], list[GripSample]]:
    """The grip problem of every constraint point: Pinocchio's wrench, the OCP's own contact forces."""
    traj = point_trajectory(ocp, x)
    wrench = gravito_inertial_wrench(ROBOT, traj)
    lam = point_forces(ocp, x)
    legs = [np.flatnonzero(traj.stance[k]) for k in range(traj.t.size)]
    return legs, [GripSample(wrench.feet_m[k, s, :2], lam[k, s], wrench.force_N[k], wrench.moment_Nm[k])
                  for k, s in enumerate(legs)]


def test_grip_is_off_by_default_and_declares_its_variables_when_on():
    off = GaitOcp(ROBOT, build_gait(config(nodes=3).gait), config(nodes=3))
    assert not off.points.aux and "grip" not in {b.family for b in off.blocks}
    ocp = grip_ocp(5.0, trunk="paper")
    rows = contact_rows(ocp.cfg.grip)
    for leg in (1, 2, 3):
        idx = aux_indices(ocp, leg)
        standing = ocp.points.swing_leg != leg
        assert np.all(idx[:, standing] >= 0) and np.all(idx[:, ~standing] == -1)
    grip = [b for b in ocp.blocks if b.family == "grip"]
    need = [b for b in grip if "adhesion" in b.label]
    balance = [b for b in grip if "balance" in b.label]
    assert len(need) == len(balance) == 3  # one of each per phase
    assert all(b.hard for b in balance) and not any(b.hard for b in need)
    assert sum(b.size for b in need) == 2 * len(rows.adhesion) * ocp.grid.size  # two stance feet at every point
    assert all(np.all(b.upper == 5.0 - ocp.cfg.grip.ocp_buffer_N) for b in need)


def test_rows_are_the_analysis_rows():
    """At the cubic-swing gait (forces balancing its motion exactly), with each foot's (f_n, m) set to the
    least-adhesion distribution of the analysis LP: the balance rows vanish — the family's
    (0, h Σλ_y, −h Σλ_x) is Pinocchio's (F_z, M_x, M_y) — and the largest contact row of each point is
    the LP's least adhesion F*, so the family's violation is max F* − (F_adh − buffer)."""
    ocp = grip_ocp(1.0, trunk="paper")
    x = cubic_swing_x(ocp, ocp.x0)
    legs, samples = point_samples(ocp, x)
    rows = contact_rows(ocp.cfg.grip)
    dists = [least_adhesion(s, rows) for s in samples]
    x = x.copy()
    for leg in (1, 2, 3):
        idx = aux_indices(ocp, leg)
        scales = [W, W * RADIUS, W * RADIUS]
        for k, (stance, dist) in enumerate(zip(legs, dists)):
            if leg - 1 in stance:
                w = dist.wrench[list(stance).index(leg - 1)]
                x[idx[:, k]] = np.array([w[F_N], *w[M_PAD]]) / scales
    least = np.array([d.adhesion_N for d in dists])
    assert least.min() > 1.0  # every point short of the 1 N asked: the rows are tested where they bind
    for block, values in block_values(ocp, x, "grip"):
        if "balance" in block.label:
            # the forces balance the motion to 1e-12 N (test_constraints); the rows are those sums times h or 1
            np.testing.assert_allclose(values, 0.0, atol=1e-12)
            continue
        per_point = values.reshape(-1, block.per_point).max(axis=1)
        cols = np.flatnonzero(ocp.grid.phase == block.phase[0])
        np.testing.assert_allclose(per_point, least[cols], rtol=1e-9)
    assert ocp.violations(x)["grip"] == pytest.approx(least.max() - (1.0 - ocp.cfg.grip.ocp_buffer_N), rel=1e-9)


@pytest.fixture(scope="module")
def binding():
    """F_adh = 3.0 N: the gait found without the family needs 3.03 N in the swing of leg 3 (at rest 2.93 N)."""
    free = grip_ocp(3.0, constraints={"grip": False})
    free_x = free.solve().x
    ocp = grip_ocp(3.0)
    return free, free_x, ocp, ocp.solve()


def test_without_the_family_the_gait_needs_more_than_the_pad_holds(binding):
    free, free_x, _, _ = binding
    check = verify_solution(free, free_x)["grip"]
    assert not check.enforced and check.violation > 0.01  # checked even when switched off
    assert free.gait.phases[check.phase].swing_leg == 3 and check.unit == "N"


def test_with_the_family_the_gait_stays_on_the_wall(binding):
    _, _, ocp, result = binding
    assert result.success
    assert result.worst_violation["grip"] <= 1e-7
    on = verify_solution(ocp, result.x)["grip"]
    assert on.enforced and on.violation <= 1e-6  # between the points too (the point buffer)
    assert ocp.gait.phases[on.phase].swing_leg == 3 and on.worst_excess > -0.01  # it binds there
    # the analysis LP at the constraint points, with the optimiser's own contact forces as the shear
    _, samples = point_samples(ocp, result.x)
    rows = contact_rows(ocp.cfg.grip)
    least = np.array([least_adhesion(s, rows, stages=1).adhesion_N for s in samples])
    assert least.max() <= 3.0 - ocp.cfg.grip.ocp_buffer_N + 1e-7
    assert least.max() >= 3.0 - ocp.cfg.grip.ocp_buffer_N - 1e-6


def test_diagnosis_names_grip_with_the_missing_adhesion():
    """F_adh = 2.5 N with the paper's trunk line (ZMP off, which that line violates in the swing of leg 2):
    the swing of leg 3 needs h W / (2 R cos(π/16)) = 2.93 N, the pads alone holding the moment about the
    horizontal support line. The diagnosis names grip there, short by that minus what the rows ask;
    the swing leg's own acceleration moves the weight's share by far less than 1 %."""
    ocp = grip_ocp(2.5, trunk="paper", constraints={"zmp": False})
    assert not ocp.solve().success
    diagnosis = diagnose(ocp, progress=lambda _m: None)
    (short,) = diagnosis.shortfalls
    assert short.family == "grip" and ocp.gait.phases[short.phase].swing_leg == 3
    asked = 2.5 - ocp.cfg.grip.ocp_buffer_N
    assert short.max_slack == pytest.approx(REST_NEED_N - asked, abs=0.01 * REST_NEED_N)
    assert short.unit == "N" and f"{short.max_slack:.4g} N" in diagnosis.text()


SMALL_GRIP = """
[experiment]
name = "small_grip"
gaits = ["baseline", "optimal"]

[grip]
radius_m = 0.01
adhesion_N = {adhesion}
friction_mu = 0.5

[output]
animation = false
figures = false  # drawn in a whole run by tests/test_cli.py, the grip figure in tests/test_grip_gait.py
simulate = false

[ocp]
nodes_per_phase = 3

[ocp.trunk]
mode = "{trunk}"

[ocp.constraints]
grip = true
zmp = {zmp}

[ocp.ipopt]
print_level = 0
"""


def test_a_run_reports_the_grip_of_both_gaits(tmp_path):
    path = tmp_path / "small_grip.toml"
    path.write_text(SMALL_GRIP.format(adhesion=3.0, trunk="free", zmp="true"))
    # N = 3 is coarse: between the points a swing hip passed its joint limit by 3 mrad (re-solved) and leg 3 its
    # reach by 0.01 mm (no re-solve moves the reach: flagged with exit status 4, issue 10); whether another local
    # optimum crosses the reach is not this test's point: the grip holds on both grids
    status = cli.main(["run", str(path), "--results-dir", str(tmp_path), "--quiet"])
    assert status in (experiment.EXIT_OK, experiment.EXIT_LIMIT_BROKEN)
    out = tmp_path / "small_grip"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["exit_status"] == status and summary["gaits"]["optimal"]["solver"]["outcome"] == "solved"
    grip_limits = [c for c in summary["gaits"]["optimal"]["limits"]["checks"] if c["limit"] == "grip"]
    assert {c["grid"] for c in grip_limits} == {"fine", "output"} and not any(c["broken"] for c in grip_limits)
    for name in ("baseline", "optimal"):
        grip = summary["gaits"][name]["grip"]
        assert grip["point_feet"]["statement"] == POINT_FEET_STATEMENT
        assert grip["least_adhesion_N"] > 2.9
        for foot in ("1", "2", "3"):
            entry = grip["per_foot"][foot]
            for key in ("required_pull_N", "adhesion_utilisation", "friction_utilisation", "cop_utilisation",
                        "min_cop_margin_m", "required_adhesion_N"):
                assert entry[key] is not None and entry[key] >= 0, (name, foot, key)
    assert summary["gaits"]["baseline"]["grip"]["least_adhesion_N"] < 3.0
    verification = summary["gaits"]["optimal"]["verification"]["grip"]
    assert verification["enforced"] and verification["violation"] <= 1e-6
    report = (out / "report.md").read_text()
    assert "## Grip on the wall" in report and "| quantity | baseline | optimal |" in report


def test_a_run_that_cannot_hold_is_diagnosed_by_the_grip_family(tmp_path):
    path = tmp_path / "small_grip.toml"
    path.write_text(SMALL_GRIP.format(adhesion=2.5, trunk="paper", zmp="false"))
    assert cli.main(["run", str(path), "--results-dir", str(tmp_path), "--quiet"]) == 1
    summary = json.loads((tmp_path / "small_grip" / "summary.json").read_text())
    (short,) = summary["gaits"]["optimal"]["diagnosis"]["shortfalls"]
    assert short["family"] == "grip" and short["swing_leg"] == 3 and short["unit"] == "N"
    assert short["max_slack"] == pytest.approx(REST_NEED_N - 2.5 + 1e-3, abs=0.01 * REST_NEED_N)
    assert "grip" in summary["gaits"]["baseline"]  # the baseline's grip is reported all the same


def test_auxiliary_names_must_be_unique():
    class SameNames(Grip):
        @staticmethod
        def _aux_name(leg: int) -> str:
            return "grip_feet"

    cfg = grip_ocp(5.0, trunk="paper").cfg
    catalogue = tuple(c for c in CATALOGUE if c is not Grip) + (SameNames,)
    with pytest.raises(ValueError, match="declared twice"):
        GaitOcp(ROBOT, build_gait(cfg.gait), cfg, catalogue=catalogue)
