"""Cost terms of the gait OCP: named, weighted where they are assembled, valued after the solve.

Each term's weight is the field of its name in `[ocp.weights]`; a term with
weight 0 is left out. An integral term is evaluated with the transcription's
quadrature weights w_m at the constraint points (composite Simpson); the
peak term is an epigraph: a variable t with rows t ≥ |τ_j(t_m)|. Units are SI.

- ``tau_sq``   ∫ Σ_j τ_j² dt                              [N² m² s]
- ``energy``   ∫ Σ_j s_j dt, s_j(t_m) ≥ |τ_j q̇_j(t_m)|      [J], an epigraph at every point (exact at the optimum)
- ``acc_reg``  ∫ Σ_i a_i² dt over all 9 coordinates       [(m or rad)² s⁻³] (docs/model.md "Numerical notes")
- ``peak_tau`` t ≥ |τ_j(t_m)| for all joints and points   [N m]
- ``mean_tau_sq`` ∫ Σ_j τ_j² dt / T, T the cycle          [N² m²] (the servos' thermal load)
- ``slowness`` T / Δy, the inverse climbing speed          [s/m]

With free timing (`schedule.py`) the quadrature weights are T_k w̄_m, T_k the phase's duration (a variable) and w̄_m
the weights over its normalised time, and T the cycle Σ T_k: `pts.quadrature()`, `pts.cycle_time()`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Protocol

import casadi as ca
import numpy as np

from tripod_opt.ocp.points import Points

PEAK_SCALE_NM = 0.01  # unit of the scaled epigraph variable and of its rows
POWER_SCALE_W = 0.01  # unit of the energy's epigraph variables and rows


class AddVariable(Protocol):
    def __call__(self, name: str, shape: tuple[int, int], lower, upper, init) -> ca.MX: ...


@dataclass
class CostRows:
    """Rows lower ≤ expr ≤ upper (scaled) that a term adds to the NLP, e.g. its epigraph."""

    expr: list = field(default_factory=list)
    lower: list = field(default_factory=list)
    upper: list = field(default_factory=list)
    # (variable, its start): the value, an expression of the motion, that the variable takes at the start
    starts: list = field(default_factory=list)


def _above_abs(rows: CostRows, bound, value, scale: float) -> None:
    """Epigraph rows bound ≥ |value| (elementwise; a scalar bound serves every entry) as bound ∓ value ≥ 0, in
    units of `scale`."""
    rows.expr.append(ca.vec(ca.vertcat(bound - value, bound + value)) / scale)
    n = 2 * int(value.numel())
    rows.lower.append(np.zeros(n))
    rows.upper.append(np.full(n, np.inf))


class CostTerm:
    """One named term of the objective; `build` returns its physical value (MX) and adds what it needs."""

    name: ClassVar[str] = ""  # its weight under [ocp.weights]
    unit: ClassVar[str] = ""

    def build(self, pts: Points, quadrature: np.ndarray, add_variable: AddVariable, rows: CostRows) -> ca.MX:
        raise NotImplementedError


def _integral(integrand: ca.MX, w) -> ca.MX:
    """Σ_m w_m Σ_rows integrand[:, m]; `w` (1, M), numbers or expressions."""
    return ca.sum2(ca.sum1(integrand) * (ca.DM(w).T if isinstance(w, np.ndarray) else w))


class TauSq(CostTerm):
    name = "tau_sq"
    unit = "N² m² s"

    def build(self, pts, quadrature, add_variable, rows):
        return _integral(pts.tau**2, quadrature)


class Energy(CostTerm):
    """∫Σ|τ_j q̇_j| dt as an epigraph: a variable s_jm ≥ |τ_j q̇_j| at every point, and the integral of s.

    Exact, and smooth for IPOPT: the rows s ∓ τ q̇ ≥ 0 are bilinear. The former smoothed integrand
    √((τq̇)² + δ²) − δ had curvature 1/δ at zero power, where an energy optimum keeps many of its points, and
    IPOPT did not converge on it within 1000 iterations. s starts at |τ q̇| of the start (`CostRows.starts`),
    so the objective is normalised by the start's own energy, as every other term is."""

    name = "energy"
    unit = "J"

    def build(self, pts, quadrature, add_variable, rows):
        power = pts.tau * pts.v[3:, :]
        if pts.free_timing:  # s T_k is the variable, so that the objective Σ w̄_m (s T_k) stays linear in it
            power = power * ca.repmat(pts.duration, power.shape[0], 1)
            quadrature = ca.DM(pts.unit_weights()).T
        # no bound s ≥ 0: the rows imply it, and with it three constraints would be active wherever the power is
        # zero (degenerate; τ² + energy took 558 iterations with it, 457 without)
        scaled = add_variable("energy_power", power.shape, -np.inf, np.inf, 0.0)
        s = scaled * POWER_SCALE_W
        _above_abs(rows, s, power, POWER_SCALE_W)
        rows.starts.append((scaled, ca.fabs(power) / POWER_SCALE_W))
        return _integral(s, quadrature)


class AccReg(CostTerm):
    name = "acc_reg"
    unit = "(m or rad)² s⁻³"

    def build(self, pts, quadrature, add_variable, rows):
        return _integral(pts.a**2, quadrature)


@dataclass(frozen=True)
class PeakTau(CostTerm):
    """Epigraph of max_{j, m} |τ_j(t_m)|; the variable starts at the largest torque limit (feasible)."""

    start_Nm: float

    name: ClassVar[str] = "peak_tau"
    unit: ClassVar[str] = "N m"

    def build(self, pts, quadrature, add_variable, rows):
        peak = add_variable("peak_tau", (1, 1), 0.0, np.inf, self.start_Nm / PEAK_SCALE_NM) * PEAK_SCALE_NM
        _above_abs(rows, peak, pts.tau, PEAK_SCALE_NM)
        return peak


class MeanTauSq(CostTerm):
    """∫ Σ τ² dt over the cycle T: the mean squared torque, the servos' thermal load. With a free cycle it does
    not reward the shortest cycle as ∫Στ² does."""

    name = "mean_tau_sq"
    unit = "N² m²"

    def build(self, pts, quadrature, add_variable, rows):
        cycle = pts.cycle_time()
        if not isinstance(cycle, float):  # each point by the cycle in its own vector
            return _integral(ca.sum1(pts.tau**2) / cycle, quadrature)
        return _integral(pts.tau**2, quadrature) / cycle


@dataclass(frozen=True)
class Slowness(CostTerm):
    """T / Δy, the inverse of the climbing speed [s/m]: weighted, a reward for climbing fast (a free cycle)."""

    stride_m: float

    name: ClassVar[str] = "slowness"
    unit: ClassVar[str] = "s/m"

    def build(self, pts, quadrature, add_variable, rows):
        cycle = pts.cycle_time(np.array([0]))
        return (cycle if isinstance(cycle, (ca.SX, ca.MX)) else ca.DM(cycle)) / self.stride_m


def cost_terms(tau_max_Nm: np.ndarray, stride_m: float) -> tuple[CostTerm, ...]:
    """Every term the config can weight, in the order the objective sums them."""
    return (TauSq(), Energy(), AccReg(), PeakTau(float(np.max(tau_max_Nm))), MeanTauSq(), Slowness(stride_m))
