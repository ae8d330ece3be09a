"""`report.md`: the comparison table of one experiment, from its summary."""

from __future__ import annotations

from tripod_opt.analysis.grip.summary import grip_markdown
from tripod_opt.outputs.execution_report import execution_markdown


def _fmt_list(values, scale=1e3) -> str:
    return " / ".join(f"{v * scale:.2f}" for v in values)


def starts_sentence(starts: dict | None, start: str) -> str:
    """Whether the optimum is the best of its starts (`ocp.starts`), with the spread and how many reached it."""
    if starts is None:
        return f"One start ({start}); `ocp.starts = K` would compare it with K − 1 others."
    if starts["best"] is None:
        return f"None of the {starts['count']} starts converged."
    spread = starts["objective_spread"]
    first = "is" if starts["first_start_is_best"] else "is not"
    return (f"Best of {starts['count']} starts: {starts['best']}, objective {starts['best_objective']:.6g}; "
            f"{starts['reached_best']} of {starts['count']} reached it (within {starts['reached_best_rel_tol']:g}), "
            f"the solved starts span {spread['min']:.6g} … {spread['max']:.6g}; the first start's optimum {first} "
            "the best.")


def servo_sentence(name: str, servo: dict) -> str:
    """Pass or fail of every joint against the servo spec, with the worst torque margin."""
    failed = [j["joint"] for j in servo["joints"] if not j["passes"]]
    verdict = "every joint passes" if not failed else "fails at " + ", ".join(failed)
    return (f"Servo sizing of `{name}` against {servo['spec']['name']}: {verdict}; smallest torque margin "
            f"{servo['min_torque_margin_Nm'] * 1e3:.1f} mN·m; a stall torque of "
            f"{servo['required_stall_Nm'] * 1e3:.1f} mN·m (same no-load speed) would do.")


def schedule_lines(schedule: dict) -> list[str]:
    """The schedule the optimiser chose (free timing, free footholds) beside the configured one, and the bounds it
    sits on."""
    active = schedule["active_bounds"]
    lines = ["Schedule chosen by the optimiser (durations free: "
             f"{'yes' if schedule['free_timing'] else 'no'}, footholds free: "
             f"{'yes' if schedule['free_footholds'] else 'no'}); the free problem "
             f"{schedule['free_solve']['status']} in {schedule['free_solve']['iterations']} iterations "
             f"({schedule['free_solve']['solve_time_s']:.2f} s), then the chosen schedule fixed in "
             f"{schedule['fixed_solve']['iterations']}:", "",
             "| phase | swing leg | configured (s) | chosen (s) | bound reached |",
             "| ---: | ---: | ---: | ---: | --- |"]
    durations = active.get("durations", [""] * len(schedule["chosen_durations_s"]))
    for k, (leg, nominal, chosen, bound) in enumerate(zip(schedule["swing_legs"], schedule["nominal_durations_s"],
                                                          schedule["chosen_durations_s"], durations)):
        lines.append(f"| {k} | {leg or 'transfer'} | {nominal:.3f} | {chosen:.3f} | {bound or '—'} |")
    cycle = active.get("cycle", "")
    lines.append(f"| cycle | | {schedule['nominal_cycle_s']:.3f} | {schedule['chosen_cycle_s']:.3f} | "
                 f"{cycle or '—'} |")
    lines += ["", "| foot | configured (x, y) mm | chosen (x, y) mm | bound reached (x, y) |",
              "| ---: | --- | --- | --- |"]
    feet = active.get("footholds", [["", ""]] * 3)
    for i, (nominal, chosen, bound) in enumerate(zip(schedule["nominal_footholds_m"], schedule["chosen_footholds_m"],
                                                     feet)):
        lines.append(f"| {i + 1} | ({nominal[0] * 1e3:.1f}, {nominal[1] * 1e3:.1f}) | ({chosen[0] * 1e3:.2f}, "
                     f"{chosen[1] * 1e3:.2f}) | {', '.join(b or '—' for b in bound)} |")
    return lines


def sensitivity_lines(name: str, entries: list[dict]) -> list[str]:
    """What each binding limit costs at the optimum (dJ*/d(limit) from the multipliers), costliest first."""
    lines = [f"What each limit costs `{name}` (the envelope theorem on the solver's multipliers: dJ*/d(limit), "
             "as % of ∫Στ² dt per unit of the limit; binding limits only):", "",
             "| limit | value | dJ*/d(limit) | loosened by one unit, the objective falls by |",
             "| --- | ---: | ---: | ---: |"]
    for e in entries:
        lines.append(f"| {e['limit']} | {e['value']:.4g} {e['unit']} | {e['percent_per_unit']:+.3g} % per {e['unit']} "
                     f"| {e['gain_percent_per_unit_loosened']:.3g} % |")
    return lines


def limits_lines(name: str, limits: dict) -> list[str]:
    """The configured limits of a gait on the fine and the output grid: reached against required, held or not."""
    verdict = ("every configured limit holds" if limits["held"]
               else "**configured limits broken: " + ", ".join(limits["broken"]) + "**")
    lines = [f"Configured limits of `{name}` on the fine grid and on the output grid: {verdict} "
             f"(broken: beyond the limit by more than {limits['tolerance_si']:g} in SI units).", "",
             "| limit | grid | reached | required | beyond the limit | where | |",
             "| --- | --- | ---: | ---: | ---: | --- | --- |"]
    for c in limits["checks"]:
        reached = "—" if c.get("reached") is None else f"{c['reached']:.3f} {c['unit']}"
        required = "—" if c.get("required") is None else f"{c['required']:g} {c['unit']}"
        excess = "undefined" if c["excess"] is None else f"{c['excess']:.3g} {c['unit']}"
        where = "—" if c["time_s"] is None else f"phase {c['phase']}, t = {c['time_s']:.3f} s"
        lines.append(f"| {c['limit']} | {c['grid']} | {reached} | {required} | {excess} | {where} |"
                     f" {'**BROKEN**' if c['broken'] else 'holds'} |")
    return lines


def report_markdown(summary: dict) -> str:
    gaits = summary["gaits"]
    names = list(gaits)
    lines = [f"# {summary['experiment']}", "",
             "Torques in mN·m, joints in the order hip1 / knee1 / hip2 / knee2 / hip3 / knee3.", ""]
    broken = [f"`{name}`: {', '.join(g['limits']['broken'])}" for name, g in gaits.items()
              if g.get("limits") and not g["limits"]["held"]]
    if broken:
        lines[2:2] = ["**Configured limits broken** (exit status 4): " + "; ".join(broken) + ".", ""]
    unsent = [f"`{name}`: " + "; ".join(f"{f['joint']} at t = {f['time_s']:.3f} s ({f['pulse_us']} µs)"
                                         for f in g["commands"]["out_of_range"])
              for name, g in gaits.items() if g.get("commands") and not g["commands"]["written"]]
    if unsent:
        lines[2:2] = ["**Servo commands not written**, pulses outside `servo.pulse_range_us` (exit status 4): "
                      + "; ".join(unsent) + ".", ""]
    lines.append("| quantity | " + " | ".join(names) + " |")
    lines.append("|---|" + "---|" * len(names))

    def row(label, fn):
        cells = []
        for name in names:
            g = gaits[name]
            try:
                cells.append(fn(g))
            except (KeyError, TypeError):
                cells.append("—")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")

    row("peak \\|τ\\| per joint", lambda g: _fmt_list(g["peak_abs_tau_Nm"]))
    row("RMS τ per joint", lambda g: _fmt_list(g["rms_tau_Nm"]))
    row("max peak \\|τ\\|", lambda g: f"{max(g['peak_abs_tau_Nm']) * 1e3:.2f}")
    row("∫Στ² dt (N²m²s)", lambda g: f"{g['tau_sq_integral_N2m2s']:.4e}")
    row("energy ∫Σ\\|τq̇\\| dt (J)", lambda g: f"{g['energy_J']:.4e}")
    phases = sorted({p for g in gaits.values() for p in g.get("zmp_min_margin_m", {})}, key=int)
    for p in phases:
        row(f"min ZMP margin, phase {p} (mm)",
            lambda g, p=p: "—" if p not in g["zmp_min_margin_m"] else (
                "degenerate" if g["zmp_min_margin_m"][p] is None else f"{g['zmp_min_margin_m'][p] * 1e3:.2f}"))
    row("max stance slip (m)", lambda g: f"{g['max_stance_slip_m']:.2e}")
    row("solve time (s)", lambda g: f"{g['solver']['solve_time_s']:.2f}")
    row("IPOPT iterations", lambda g: str(g["solver"]["iterations"]))
    row("status", lambda g: g["solver"]["status"])
    for name in names:
        g = gaits[name]
        if g.get("cost_terms"):
            lines += ["", f"Cost terms of `{name}` (start: {g['solver'].get('start', '?')}):", ""]
            lines += [f"- {k}: {v:.6g} (weight {g['weights'][k]:g})" for k, v in g["cost_terms"].items()]
        if g.get("cost_terms"):
            lines += ["", starts_sentence(g.get("starts"), g["solver"].get("start", "?"))]
        if g.get("schedule"):
            lines += ["", *schedule_lines(g["schedule"])]
        if g.get("sensitivities"):
            lines += ["", *sensitivity_lines(name, g["sensitivities"])]
        if g.get("servo"):
            lines += ["", servo_sentence(name, g["servo"])]
        if g.get("verification"):
            lines += ["", f"Fine-grid verification of `{name}` (worst violation per family):", ""]
            for k, v in g["verification"].items():
                where = "" if v["time_s"] is None else f" (phase {v['phase']}, t = {v['time_s']:.3f} s)"
                enforced = "" if v["enforced"] else ", not enforced"
                lines.append(f"- {k}: {v['violation']:.3g} {v['unit']}{where}, {v['points']} points{enforced}")
        if g.get("limits"):
            lines += ["", *limits_lines(name, g["limits"])]
        if g.get("failure"):
            lines += ["", f"`{name}` has no optimum:", "", "```", g["failure"]["text"], "```"]
        if g.get("diagnosis"):
            lines += ["", f"`{name}` is infeasible. Diagnosis:", "", "```", g["diagnosis_text"], "```"]
    grips = {name: g["grip"] for name, g in gaits.items() if g.get("grip")}
    if grips:
        lines += ["", grip_markdown(grips).rstrip("\n")]
    for name, g in gaits.items():
        if g.get("skipped"):
            lines += ["", f"No `{name}`: {g['skipped']}."]
    if all("tau_sq_integral_N2m2s" in gaits.get(name, {}) for name in ("baseline", "optimal")):
        b, o = gaits["baseline"], gaits["optimal"]
        d_int = 100 * (o["tau_sq_integral_N2m2s"] / b["tau_sq_integral_N2m2s"] - 1)
        d_peak = 100 * (max(o["peak_abs_tau_Nm"]) / max(b["peak_abs_tau_Nm"]) - 1)
        lines += ["", f"Optimal vs baseline: ∫Στ² dt {d_int:+.1f} %, max peak |τ| {d_peak:+.1f} %."]
    if summary.get("execution"):
        lines += ["", execution_markdown(summary["execution"]).rstrip("\n")]
    return "\n".join(lines) + "\n"
