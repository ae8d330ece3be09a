"""Why the warm re-solve is not an SQP: full-step SQP with the exact Hessian against the QP solvers at hand.

Run: `.venv/bin/python benchmarks/warm_sqp.py` (about a minute).

The fast-solves issue asks for a warm re-solve after the ZMP margin changes from 5 mm to 6 mm in 0.2 s;
IPOPT's warm start takes 11 interior-point iterations (`benchmarks/solve_time.py` section 2). An SQP method
warm-started at the 5 mm optimum would take fewer iterations if each QP were solved fast. This script tests that
on the stage-wise NLP of the fatrop route (`ocp/stagewise.py`), whose structure HPIPM can use:

1. SQP with the exact Lagrangian Hessian and full steps, each QP solved to 1e-12 by IPOPT (slow, but exact):
   how many SQP iterations the change needs and which optimum it reaches;
2. the same SQP with HPIPM as the QP solver (CasADi's `hpipm` conic, on the stage layout), with the exact Hessian
   and with 1 added to its diagonal;
3. the inertia of the QP's Hessian (eigenvalues of its stage blocks) at the 5 mm optimum.

It prints, per SQP iteration, the QP solver's status, its time, the step's size (max |Δw|, scaled variables),
the largest constraint violation after the step and ∫Στ², and the cold and IPOPT-warm optima at 6 mm beside them.
docs/optimisation.md ("Speed") quotes its figures.
"""

from __future__ import annotations

import os
import sys
import time

import casadi as ca
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from solve_time import EXPERIMENT, WARM_MARGIN_M, build, tau_sq  # noqa: E402
from tripod_opt.config.load import load_config, replace_section  # noqa: E402
from tripod_opt.model.robot import load_robot  # noqa: E402
from tripod_opt.ocp.stagewise import StagewiseNlp  # noqa: E402

ITERATIONS = 5
HPIPM_STATUS = {0: "solved", 1: "at its iteration limit", 2: "at its minimum step", 3: "NaN"}


def qp_solvers(stagewise: StagewiseNlp, h_sp: ca.Sparsity, a_sp: ca.Sparsity) -> dict[str, ca.Function]:
    lay = stagewise.layout
    common = {"print_time": False, "error_on_fail": False}
    exact = {"nlpsol": "ipopt", "nlpsol_options": {"ipopt.print_level": 0, "ipopt.tol": 1e-12, "print_time": False}}
    hpipm = {"N": lay.n_stages - 1, "nx": list(lay.nx), "nu": list(lay.nu), "ng": list(lay.ng),
             "hpipm": {"iter_max": 100}}
    return {"IPOPT (exact QP)": ca.conic("qp_exact", "nlpsol", {"h": h_sp, "a": a_sp}, {**common, **exact}),
            "HPIPM": ca.conic("qp_hpipm", "hpipm", {"h": h_sp, "a": a_sp}, {**common, **hpipm})}


def main() -> None:
    cfg = load_config(EXPERIMENT)
    cfg = replace_section(cfg, "ocp", ipopt={**cfg.ocp.ipopt, "print_level": 0})
    robot = load_robot()
    built = build(robot, cfg)
    previous = built.ocp.solve()
    moved = built.ocp.with_config(replace_section(cfg, "stability", zmp_margin_m=WARM_MARGIN_M))
    cold = moved.solve()
    moved.build_solver(warm=True)
    warm = moved.solve(warm=previous)
    print(f"at {WARM_MARGIN_M * 1e3:g} mm: cold IPOPT {cold.iterations} it, ∫Στ² {tau_sq(cold):.8e}; warm IPOPT from "
          f"the 5 mm optimum {warm.iterations} it, {warm.solve_time_s:.3f} s, ∫Στ² {tau_sq(warm):.8e}")

    stagewise = StagewiseNlp(moved)
    nlp, lay, p = stagewise.nlp, stagewise.layout, moved.p0
    lbx, ubx, lbg, ubg = stagewise.bounds(moved)
    # the full symmetric Hessian pattern, with the diagonal (for the regularised variant)
    rows, cols = (np.asarray(a) for a in nlp.hess_sparsity.get_triplet())
    n = nlp.n_x
    h_sp = ca.Sparsity.triplet(n, n, np.r_[rows, cols, np.arange(n)].tolist(), np.r_[cols, rows, np.arange(n)].tolist())
    h_rows, h_cols = (np.asarray(a) for a in h_sp.get_triplet())
    a_sp = nlp.jac_sparsity
    w0 = stagewise.to_stagewise(previous.x)
    lam0 = np.zeros(nlp.n_g)
    lam0[lay.row_index] = previous.lam_g  # the carried copies' rows are linear: their multipliers do not matter

    def hessian(w, lam, delta) -> ca.DM:
        dense = np.zeros((n, n))
        np.add.at(dense, (rows, cols), nlp.hessian(w, p, 1.0, lam))
        dense = dense + np.triu(dense, 1).T + delta * np.eye(n)
        return ca.DM(h_sp, dense[h_rows, h_cols])

    dense = hessian(w0, lam0, 0.0).full()
    bounds = np.r_[0, np.cumsum(np.array(lay.nx) + np.array(lay.nu))]
    eig = np.concatenate([np.linalg.eigvalsh(dense[a:b, a:b]) for a, b in zip(bounds[:-1], bounds[1:]) if b > a])
    tiny = 1e-10 * np.abs(eig).max()
    print(f"QP Hessian at the 5 mm optimum: of its {eig.size} stage-block eigenvalues {np.sum(eig < -tiny)} are "
          f"negative (down to {eig.min():.3g}), {np.sum(np.abs(eig) <= tiny)} zero (|λ| ≤ {tiny:.1g}: the carried "
          f"copies and variables the rows fix) and {np.sum(eig > tiny)} positive (up to {eig.max():.3g})")

    for name, qp in qp_solvers(stagewise, h_sp, a_sp).items():
        for delta in (0.0, 1.0) if name == "HPIPM" else (0.0,):
            print(f"\nSQP, full steps, QPs by {name}" + (f", Hessian + {delta:g} I" if delta else ", exact Hessian"))
            w, lam, lam_x = w0.copy(), lam0.copy(), np.zeros(n)
            for k in range(ITERATIONS):
                g = nlp.g(w, p)
                h = hessian(w, lam, delta)
                a = ca.DM(a_sp, nlp.jacobian(w, p))
                start = time.perf_counter()
                sol = qp(h=h, g=nlp.gradient(w, p), a=a, lba=lbg - g, uba=ubg - g, lbx=lbx - w, ubx=ubx - w,
                         lam_a0=lam, lam_x0=lam_x)
                seconds = time.perf_counter() - start
                stats = qp.stats()
                status = HPIPM_STATUS.get(stats.get("return_status"), stats.get("return_status", "?"))
                if name != "HPIPM":
                    status = "solved" if stats.get("success") else "failed"

                step = np.array(sol["x"]).ravel()
                w = w + step
                lam, lam_x = np.array(sol["lam_a"]).ravel(), np.array(sol["lam_x"]).ravel()
                g = nlp.g(w, p)
                violation = max(np.max(np.maximum(np.maximum(lbg - g, g - ubg), 0)),
                                np.max(np.maximum(np.maximum(lbx - w, w - ubx), 0)))
                value = moved.cost_terms(stagewise.from_stagewise(w))["tau_sq"]
                print(f"  {k + 1}: QP {status} in {seconds:.3f} s; step {np.abs(step).max():.2e}, "
                      f"violation {violation:.2e}, ∫Στ² {value:.8e}")
                if not np.isfinite(violation) or violation > 1e3:
                    print("  diverged")
                    break


if __name__ == "__main__":
    main()
