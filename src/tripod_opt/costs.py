"""Cost terms of the gait OCP: named, weighted where they are assembled, valued after the solve.

Each term is an integral over the cycle evaluated with the transcription's
quadrature weights w_m at the constraint points (composite Simpson), or
(``peak_tau``) an epigraph variable. Units are SI; the weights come from
`[ocp.weights]`.

- ``tau_sq``   ∫ Σ_j τ_j² dt                              [N² m² s]
- ``peak_tau`` t ≥ |τ_j(t_m)| for all joints and points   [N m]
- ``energy``   ∫ Σ_j √((τ_j q̇_j)² + δ²) − δ dt           [J], δ smooths |·| at zero power
- ``acc_reg``  ∫ Σ_i a_i² dt over all 9 coordinates       [(m or rad)² s⁻³] (DESIGN.md "Numerical notes")
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from tripod_opt.constraints import PointSet

ENERGY_SMOOTHING_W = 1e-5


def tau_sq(ps: PointSet, w: np.ndarray) -> ca.MX:
    return ca.sum2(ca.sum1(ps.tau**2) * ca.DM(w).T)


def acc_reg(ps: PointSet, w: np.ndarray) -> ca.MX:
    return ca.sum2(ca.sum1(ps.a**2) * ca.DM(w).T)


def energy(ps: PointSet, w: np.ndarray) -> ca.MX:
    power = ps.tau * ps.v[3:, :]
    smooth = ca.sqrt(power**2 + ENERGY_SMOOTHING_W**2) - ENERGY_SMOOTHING_W
    return ca.sum2(ca.sum1(smooth) * ca.DM(w).T)


INTEGRAL_TERMS = {"tau_sq": tau_sq, "energy": energy, "acc_reg": acc_reg}
