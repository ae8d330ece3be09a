"""Small OCPs and hand-made decision vectors shared by the OCP test files.

The decision vector's layout is private to `GaitOcp`; the helpers here find
where a channel or a contact force lives by evaluating the symbolic matrices
at x = 1, 2, 3, … (every entry is one scaled variable times a constant), so
the tests never depend on the order in which the OCP adds its variables.
"""

from __future__ import annotations

import functools
import json

import casadi as ca
import numpy as np

from tripod_opt.analysis.dynamics import analyse_torques
from tripod_opt.config.load import parse_config
from tripod_opt.model.kinematics import ik_core, rates_core
from tripod_opt.model.robot import load_robot
from tripod_opt.motion.gait import build_gait
from tripod_opt.motion.trajectory import Trajectory
from tripod_opt.ocp.channels import ChannelId
from tripod_opt.ocp.problem import GaitOcp
from tripod_opt.testing import transfer_schedule  # noqa: F401  (the tests take it from here)

ROBOT = load_robot()
TRUNK = ChannelId()
QUIET = {"print_level": 0}


def config(nodes: int = 3, trunk: str = "paper", constraints: dict | None = None, margin: float = 0.0,
           phases: list[dict] | None = None, ipopt: dict | None = None, scheme: str = "hermite_simpson",
           weights: dict | None = None, points: int = 4, limit_rows: str = "all"):
    """The test problems' config. `limit_rows` defaults to "all" (the package's default is "screened"): these
    problems test every family's rows, the velocity and torque limits' too."""
    table = {
        "ocp": {"nodes_per_phase": nodes, "scheme": scheme, "points_per_interval": points, "trunk": {"mode": trunk},
                "limit_rows": limit_rows,
                "constraints": constraints or {}, "weights": weights or {}, "ipopt": {**QUIET, **(ipopt or {})}},
        "stability": {"zmp_margin_m": margin},
    }
    if phases is not None:
        table["gait"] = {"phases": phases}
    return parse_config(table)


@functools.cache
def _cached(key: str) -> GaitOcp:
    cfg = config(**json.loads(key))
    return GaitOcp(ROBOT, build_gait(cfg.gait), cfg)


def build(**kwargs) -> GaitOcp:
    """A GaitOcp for `config(**kwargs)`, built once per session (treat it as read-only)."""
    return _cached(json.dumps(kwargs, sort_keys=True))


def _indices(ocp: GaitOcp, expr: ca.MX, unit: float = 1.0) -> np.ndarray:
    """Index into x of each entry of `expr` (entries are unit · x[i]); −1 where the entry is constant zero."""
    fn = ca.Function("where", [ocp.x], [expr])
    probe = np.arange(ocp.x.shape[0], dtype=float) + 1.0
    values = np.array(fn(probe)) / unit
    return np.rint(values).astype(int) - 1


def channel_indices(ocp: GaitOcp, cid: ChannelId) -> np.ndarray:
    """(nz, n_cols) indices of the scaled channel matrix in x."""
    return _indices(ocp, ocp.channels[cid].sym)


def force_indices(ocp: GaitOcp) -> np.ndarray:
    """(6, M) indices of the contact forces (in units of the weight) in x; −1 for a swinging foot."""
    return _indices(ocp, ocp.force_variables, ROBOT.weight_N)


def set_channel(ocp: GaitOcp, x: np.ndarray, cid: ChannelId, phys: np.ndarray) -> np.ndarray:
    x = x.copy()
    ch = ocp.channels[cid]
    x[channel_indices(ocp, cid)] = phys / ch.scale[:, None]
    return x


def set_forces(ocp: GaitOcp, x: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """Contact forces (M, 3, 2) [N] at the constraint points into x (swinging feet ignored)."""
    x = x.copy()
    idx = force_indices(ocp)
    flat = forces.transpose(1, 2, 0).reshape(6, -1)  # row 2 i + c, column m
    mask = idx >= 0
    x[idx[mask]] = flat[mask] / ROBOT.weight_N
    return x


def point_forces(ocp: GaitOcp, x: np.ndarray) -> np.ndarray:
    """(M, 3, 2) contact forces at the constraint points."""
    return ocp.values(x, ocp.points.forces)[0].reshape(3, 2, -1).transpose(2, 0, 1)


def point_trajectory(ocp: GaitOcp, x: np.ndarray) -> Trajectory:
    """The motion at the constraint points, resampled in numpy by `GaitOcp.trajectory`.

    The last point of a phase belongs to that phase (the OCP's convention);
    `trajectory` labels a switch time with the next phase, so those points are
    taken 1e-12 s early (an error of order 1e-12 · rate).
    """
    t = ocp.grid.t.copy()
    last = np.r_[ocp.grid.phase[1:] != ocp.grid.phase[:-1], False]
    t[last] -= 1e-12
    traj = ocp.trajectory(x, t)
    np.testing.assert_array_equal(traj.phase, ocp.grid.phase)
    return traj


def resolved_forces(ocp: GaitOcp, x: np.ndarray) -> np.ndarray:
    """Least-Στ² contact forces balancing the base rows for the motion of x at the constraint points."""
    return analyse_torques(ROBOT, point_trajectory(ocp, x)).contact_forces


def trunk_at(ocp: GaitOcp, x: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if not ocp.free_trunk:
        return ocp.gait.paper_trunk(t)
    grid = ocp.channels[TRUNK].grid
    values = ocp.channel_values(x)[TRUNK]
    cq, cv, ca_ = grid.coefficients(np.array([t]))
    return (values @ cq)[:, 0], (values @ cv)[:, 0], (values @ ca_)[:, 0]


def cubic_swing_x(ocp: GaitOcp, x: np.ndarray) -> np.ndarray:
    """x with every swing leg on the cubic (in joint space) that leaves and lands at rest in the world.

    A cubic has a linear acceleration, which both transcription schemes
    represent exactly, so the result has zero collocation defects and
    satisfies the swing family exactly; the contact forces are then resolved
    for the new motion, so the dynamics family holds too.
    """
    branch = ocp.cfg.robot.knee_branch
    for phase in ocp.gait.swing_phases:
        cid = ChannelId(phase.index)
        grid = ocp.channels[cid].grid
        i = phase.swing_leg - 1
        leg = ROBOT.legs[i]
        ends = []
        for t, foot in ((phase.start_s, phase.footholds_start_m[i]), (phase.end_s, phase.footholds_end_m[i])):
            pose, pose_d, pose_dd = trunk_at(ocp, x, t)
            q2, q3 = ik_core(leg, pose, foot, branch[i])
            rates = rates_core(leg, pose, pose_d, pose_dd, q2, q3)
            ends.append((np.array([q2, q3]), np.array(rates[:2])))
        (q0, v0), (q1, v1) = ends
        duration = phase.duration_s

        def motion(t, q0=q0, v0=v0, q1=q1, v1=v1, start=phase.start_s, duration=duration):
            s = (np.asarray(t) - start)[None, :]
            c2 = (3 * (q1 - q0) - (2 * v0 + v1) * duration) / duration**2
            c3 = (2 * (q0 - q1) + (v0 + v1) * duration) / duration**3
            c2, c3, a0, b0 = c2[:, None], c3[:, None], q0[:, None], v0[:, None]
            return (a0 + b0 * s + c2 * s**2 + c3 * s**3, b0 + 2 * c2 * s + 3 * c3 * s**2, 2 * c2 + 6 * c3 * s)

        nodes, inner = grid.knot_times()
        X = grid.from_knots(*motion(nodes), motion(inner)[2])
        x = set_channel(ocp, x, cid, X)
    return set_forces(ocp, x, resolved_forces(ocp, x))


def block_values(ocp: GaitOcp, x: np.ndarray, family: str) -> list[tuple]:
    """(block, values) of one family at x."""
    return [(b, v) for b, v in zip(ocp.blocks, ocp.block_values(x)) if b.family == family]


def excess(block, values: np.ndarray) -> np.ndarray:
    """Physical bound violation per row (≤ 0 when satisfied)."""
    return np.maximum(block.lower - values, values - block.upper)


def family_named(ocp: GaitOcp, name: str):
    """The constraint-family object of that name the OCP was built with."""
    return next(f for f in ocp.families if f.name == name)


def zmp_row_margin_m(ocp: GaitOcp) -> float:
    """The margin the ZMP rows impose at the constraint points: configured margin plus the point buffer."""
    zmp = family_named(ocp, "zmp")
    return zmp.margin_m + zmp.buffer_m
