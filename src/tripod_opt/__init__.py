"""tripod_opt: the Hazra & Hui tripod climbing robot, rebuilt on Pinocchio and optimised with CasADi/IPOPT.

Data flows one way: config → model → gait → trajectory (baseline or optimum)
→ analysis (dynamics, stability, metrics) → plots and results files.
"""

import os

# IPOPT factorises KKT systems of a few thousand rows with MUMPS on CasADi's OpenBLAS (loaded with the first IPOPT
# solver, after this import). On such matrices a second BLAS thread mostly spins: the headline solve and the elastic
# decision of an infeasible case took 15-25 % longer in wall time with two threads on 2 cores, and spent 10x the
# system time (docs/optimisation.md, "Robustness"). So one thread, unless the user chose.
if "OPENBLAS_NUM_THREADS" not in os.environ and "OMP_NUM_THREADS" not in os.environ:
    os.environ["OPENBLAS_NUM_THREADS"] = "1"

__version__ = "0.1.0"
