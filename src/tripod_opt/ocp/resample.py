"""A solution of the gait OCP as a motion: every channel read at any times, exactly as the transcription defines
the motion between the nodes (free timing: on each phase's normalised time, d/dt = (1/T_k) d/ds), the stance legs
by IK, on the schedule the solution has (`GaitOcp.chosen_gait`)."""

from __future__ import annotations

import numpy as np

from tripod_opt.motion.assembly import assemble_phase, stack_rows
from tripod_opt.motion.trajectory import Trajectory, phase_labels
from tripod_opt.ocp.channels import ChannelId


def resampled(ocp, x: np.ndarray, t: np.ndarray) -> Trajectory:
    """The motion of `ocp`'s solution x at times t of its schedule (`GaitOcp.chosen_gait`)."""
    t = np.asarray(t, float)
    values = ocp.channel_values(x)
    gait = ocp.chosen_gait(x)
    phase_idx, swing, footholds = phase_labels(gait, t)
    if ocp.schedule.free_timing:
        trunk = None
    elif ocp.free_trunk:
        coeffs = ocp.channels[ChannelId()].grid.coefficients(t)
        trunk = [values[ChannelId()] @ c for c in coeffs]  # (3, K) each
    else:
        trunk = [x.T for x in ocp.gait.paper_trunk_path(t)]
    q, v, a = (np.zeros((t.size, 9)) for _ in range(3))
    for phase in gait.phases:
        rows = np.flatnonzero(phase_idx == phase.index)
        if rows.size == 0:
            continue
        at, scale = t[rows], (1.0, 1.0, 1.0)
        if ocp.schedule.free_timing:  # the phase's normalised time, and d/dt = (1/T) d/ds
            at = np.clip((t[rows] - phase.start_s) / phase.duration_s, 0.0, 1.0)
            scale = (1.0, 1.0 / phase.duration_s, phase.duration_s**-2)
            cid = ChannelId(phase.index, trunk=True)
            part = tuple(c * (values[cid] @ m) for c, m in zip(scale, ocp.channels[cid].grid.coefficients(at)))
        else:
            part = tuple(x[:, rows] for x in trunk)
        swing_part = None
        if phase.is_swing:
            cid = ChannelId(phase.index)
            swing_part = tuple(tuple(c * (values[cid] @ m))
                               for c, m in zip(scale, ocp.channels[cid].grid.coefficients(at)))
        parts = assemble_phase(ocp.robot, phase, ocp.cfg.robot.knee_branch, tuple(tuple(x) for x in part),
                               swing_part)
        for out, part_rows in zip((q, v, a), parts):
            out[rows] = stack_rows(part_rows, rows.size)
    return Trajectory(t=t, q=q, v=v, a=a, phase=phase_idx, swing_leg=swing, footholds=footholds)
