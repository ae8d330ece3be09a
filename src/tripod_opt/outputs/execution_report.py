"""The execution's files and its paragraph of report.md (`execution.stage.ExecutionResult`)."""

from __future__ import annotations

from pathlib import Path

from tripod_opt.execution.stage import ExecutionResult
from tripod_opt.outputs.results import write_json, write_motion


def write_execution(out: Path, result: ExecutionResult) -> None:
    """execution_<gait>.npz, execution_<gait>_worst.npz (trajectory contract) and execution_samples.json."""
    for name, arrays in result.files().items():
        write_motion(out / name, arrays)
    samples = result.samples()
    if samples:
        write_json(out / "execution_samples.json", samples)


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def _margin_mm(x: float | None) -> str:
    """A ZMP margin in mm; beyond a metre outside the line (the resultant nearly along it) only that is said."""
    if x is None:
        return "—"
    return f"{x * 1e3:.2f}" if x > -1.0 else "< −1000"


def execution_markdown(entry: dict) -> str:
    """The execution paragraph: the nominal verdict of each gait, and the Monte Carlo's rates and failures."""
    lines = ["## Execution", ""]
    how = (f"{entry['mode']} control on `{entry['robot']}` (rotor inertia {entry['armature_kgm2']:g} kg m², RK4 "
           f"{entry['dt_s'] * 1e3:g} ms, commands held {entry['command_period_s'] * 1e3:g} ms)")
    lines.append(f"Each gait executed by {how}; a failure is the first of: the grip (checked every "
                 f"{min(entry['grip_checked_every_s'].values()) * 1e3:g} ms), a ZMP margin below zero, a joint limit, "
                 f"a servo on its torque line longer than {entry['max_saturation_s']:g} s, divergence.")
    lines.append("")
    for name, g in entry["gaits"].items():
        nominal = g["nominal"]
        verdict = "succeeds" if nominal["success"] else (
            f"fails: {nominal['failure']['kind']} at t = {nominal['failure']['time_s']:.3f} s "
            f"(phase {nominal['failure']['phase']})")
        lines.append(f"- `{name}`, no model error: {verdict}; max tracking error "
                     f"{nominal['max_tracking_error_rad'] * 1e3:.1f} mrad, grip need {nominal['grip_need_N']:.2f} N.")
    model = entry.get("error_model")
    if model:
        lines += ["", f"Monte Carlo: {model['samples']} samples (seed {model['seed']}), the same for every gait: "
                  f"masses ±{model['mass_pct']:g} %, centres of mass ±{model['com_offset_m'] * 1e3:g} mm, link lengths "
                  f"±{model['link_length_m'] * 1e3:g} mm, footholds ±{model['foothold_m'] * 1e3:g} mm, servo gains "
                  f"±{model['servo_gain_pct']:g} %, command delay 0–{model['command_delay_s'] * 1e3:g} ms, angle "
                  f"noise σ = {model['angle_noise_rad'] * 1e3:g} mrad.", "",
                  "| gait | success | commonest first failure | median min ZMP margin (mm) | median peak grip "
                  "utilisation | F_adh for 95 % (N) |", "| --- | ---: | --- | ---: | ---: | ---: |"]
        for name, g in entry["gaits"].items():
            common = g["commonest_failure"]
            margin = g["min_zmp_margin_m"]["median"]
            grip = g["peak_grip_utilisation"]["median"]
            need = g["adhesion_for_95pct_N"]
            lines.append(f"| `{name}` | {g['successes']} / {g['samples']} ({_pct(g['success_rate'])}) | "
                         + (f"{common['kind']} ({common['samples']})" if common else "none") + " | "
                         + _margin_mm(margin) + " | "
                         + ("—" if grip is None else f"{grip:.2f}") + " | "
                         + ("not reachable" if need is None or need == float("inf") else f"{need:.2f}") + " |")
        if "paired" in entry:
            p = entry["paired"]
            lines += ["", f"Same samples: both succeed {p['both']}, only the optimum {p['only_optimal']}, only the "
                      f"baseline {p['only_baseline']}, neither {p['neither']}. "
                      f"{entry['worker_time_per_sample_s']:.3f} s of worker time per sample and gait, "
                      f"{entry['wall_time_s']:.1f} s wall on {entry['workers']} worker(s)."]
    return "\n".join(lines) + "\n"
