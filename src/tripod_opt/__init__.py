"""tripod_opt: the Hazra & Hui tripod climbing robot, rebuilt on Pinocchio and optimised with CasADi/IPOPT.

Data flows one way: config → model → gait → trajectory (baseline or optimum)
→ analysis (dynamics, stability, metrics) → plots and results files.
"""

__version__ = "0.1.0"
