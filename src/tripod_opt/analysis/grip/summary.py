"""What a run reports of the grip: the `grip` entry of one gait in summary.json and the report.md section.

SI units in the key names; JSON has no infinity, so an adhesion no pad can supply is `null` (the
statement next to it says why). `grip_entry` is what `experiment` calls per gait.
"""

from __future__ import annotations

import math

import numpy as np

from tripod_opt.analysis.grip.gait import GripAnalysis, analyse_grip
from tripod_opt.analysis.metrics import GaitAnalysis
from tripod_opt.config.hardware_sections import GripConfig
from tripod_opt.model.robot import N_LEGS, Robot
from tripod_opt.motion.gait import Gait
from tripod_opt.motion.trajectory import Trajectory

POINT_FEET_STATEMENT = "infeasible for point feet"


def grip_entry(robot: Robot, gait: Gait, analysis: GaitAnalysis, cfg: GripConfig) -> tuple[GripAnalysis, dict]:
    """The grip of one analysed gait and its `grip` entry in summary.json (what a run reports per gait).

    The shear is the gait's own in-plane solution, `analysis.torques.contact_forces`, the forces its
    torques were computed with.
    """
    grip = analyse_grip(robot, analysis.traj, analysis.torques.contact_forces, cfg)
    return grip, grip_summary(gait, grip)

def _json_float(x: float) -> float | None:
    """JSON has no inf or NaN: those become null (the text next to them says why)."""
    return float(x) if math.isfinite(x) else None


def _where(gait: Gait, traj: Trajectory, k: int) -> dict:
    phase = gait.phases[int(traj.phase[k])]
    return {"time_s": float(traj.t[k]), "phase": phase.index, "swing_leg": phase.swing_leg}


def _nan_extreme(values: np.ndarray, largest: bool = True) -> float:
    """nanmax / nanmin that returns NaN for an all-NaN array instead of warning."""
    values = np.asarray(values, dtype=float)
    if np.all(np.isnan(values)):
        return math.nan
    return float(np.nanmax(values) if largest else np.nanmin(values))


def _peak(values: np.ndarray) -> int:
    """Index of the largest value, inf counting as largest and NaN ignored."""
    finite = np.where(np.isnan(values), -np.inf, values)
    return int(np.argmax(finite))


def least_adhesion_by_phase(gait: Gait, traj: Trajectory, least: np.ndarray) -> dict[str, float | None]:
    """max over each phase's samples of the least F_adh [N] (null: no F_adh suffices), keyed by phase index."""
    return {str(p.index): _json_float(float(np.max(least[traj.phase == p.index]))) for p in gait.phases
            if np.any(traj.phase == p.index)}


def grip_summary(gait: Gait, grip: GripAnalysis) -> dict:
    """The `grip` entry of one gait in summary.json (SI units in the key names; null = infinite)."""
    cfg, traj = grip.config, grip.traj
    worst = _peak(grip.least_adhesion_N)
    least = float(grip.least_adhesion_N[worst])
    point_worst = _peak(grip.point_feet_adhesion_N)
    point_least = float(grip.point_feet_adhesion_N[point_worst])
    point_bad = ~np.isfinite(grip.point_feet_adhesion_N)
    per_foot = {}
    for i in range(N_LEGS):
        pull = grip.pull_N[:, i]
        peak_pull = _nan_extreme(pull)  # NaN: the foot never has a distribution (point feet, swing only)
        per_foot[str(i + 1)] = {
            "required_pull_N": _json_float(max(peak_pull, 0.0) if math.isfinite(peak_pull) else peak_pull),
            "peak_pull_at": _where(gait, traj, _peak(pull)) if peak_pull > 0 else None,
            "required_adhesion_N": _json_float(_nan_extreme(grip.foot_adhesion_N[:, i])),
            "adhesion_utilisation": _json_float(_nan_extreme(grip.adhesion_utilisation[:, i])),
            "friction_utilisation": _json_float(_nan_extreme(grip.friction_utilisation[:, i])),
            "cop_utilisation": _json_float(_nan_extreme(grip.cop_utilisation[:, i])),
            "min_cop_margin_m": _json_float(_nan_extreme(grip.cop_margin_m[:, i], largest=False)),
        }
    size = {"radius_m": cfg.radius_m} if cfg.pad_shape == "circle" else {"half_sizes_m": list(cfg.half_sizes_m)}
    pad = {"shape": cfg.pad_shape, **size, "description": cfg.describe_pad()}
    return {
        "pad": pad,
        "adhesion_N": cfg.adhesion_N,
        "friction_mu": cfg.friction_mu,
        "polygon_facets": cfg.polygon_facets,
        "shear": "planned",
        "feasible": bool(least <= cfg.adhesion_N),
        "least_adhesion_N": _json_float(least),
        "least_adhesion_at": _where(gait, traj, worst),
        "least_adhesion_by_phase_N": least_adhesion_by_phase(gait, traj, grip.least_adhesion_N),
        "grip_utilisation": _json_float(least / cfg.adhesion_N) if cfg.adhesion_N > 0 else None,
        "per_foot": per_foot,
        "point_feet": {
            "least_adhesion_N": _json_float(point_least),
            "least_adhesion_at": _where(gait, traj, point_worst),
            "infeasible_fraction": float(point_bad.mean()),
            "infeasible_phases": sorted({int(p) for p in traj.phase[point_bad]}),
            "statement": POINT_FEET_STATEMENT if point_bad.any() else "feasible for point feet",
        },
        "max_abs_out_of_plane_moment_Nm": float(np.abs(grip.wrench.moment_Nm[:, :2]).max()),
        "max_in_plane_residual": float(np.abs(grip.in_plane_residual).max()),
    }


def _fmt(value: float | None, unit_scale: float = 1.0, digits: int = 3) -> str:
    return "∞" if value is None else f"{value * unit_scale:.{digits}g}"


def _fmt_at(at: dict | None) -> str:
    if at is None:
        return "—"
    phase = f"swing {at['swing_leg']}" if at["swing_leg"] else "transfer"
    return f"t = {at['time_s']:.2f} s ({phase}, phase {at['phase']})"


def grip_markdown(grips: dict[str, dict]) -> str:
    """The report.md section: one column per gait, from `grip_summary` entries keyed by gait name."""
    names = list(grips)
    first = grips[names[0]]
    lines = ["## Grip on the wall", "",
             f"Foot model: {first['pad']['description']}, adhesion F_adh = {first['adhesion_N']:g} N, "
             f"μ = {first['friction_mu']:g} ({first['polygon_facets']}-facet inner polygons); shear forces from the "
             "planned in-plane solution. Forces in N; utilisations are required / available, max over the cycle.",
             "",
             "| quantity | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]

    def row(label: str, cell) -> None:
        lines.append(f"| {label} | " + " | ".join(cell(grips[n]) for n in names) + " |")

    row("least F_adh, this pad (N)", lambda g: _fmt(g["least_adhesion_N"]))
    row("  … where it peaks", lambda g: _fmt_at(g["least_adhesion_at"]))
    row("feasible with F_adh", lambda g: "yes" if g["feasible"] else "**no**")
    row("least F_adh, point feet (N)", lambda g: _fmt(g["point_feet"]["least_adhesion_N"]))
    row("point feet", lambda g: g["point_feet"]["statement"] + (
        f" ({100 * g['point_feet']['infeasible_fraction']:.0f} % of samples)"
        if g["point_feet"]["infeasible_fraction"] else ""))
    for foot in ("1", "2", "3"):
        row(f"foot {foot}: required pull (N)", lambda g, f=foot: _fmt(g["per_foot"][f]["required_pull_N"]))
        row(f"foot {foot}: … at", lambda g, f=foot: _fmt_at(g["per_foot"][f]["peak_pull_at"]))
        row(f"foot {foot}: adhesion / friction / CoP utilisation",
            lambda g, f=foot: " / ".join(_fmt(g["per_foot"][f][key], digits=2) for key in
                                        ("adhesion_utilisation", "friction_utilisation", "cop_utilisation")))
        row(f"foot {foot}: min CoP margin (mm)", lambda g, f=foot: _fmt(g["per_foot"][f]["min_cop_margin_m"], 1e3))
    row("max \\|M_x\\|, \\|M_y\\| about the wall (N·m)", lambda g: _fmt(g["max_abs_out_of_plane_moment_Nm"]))
    return "\n".join(lines) + "\n"
