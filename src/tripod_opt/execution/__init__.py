"""Execution of a plan by simulated actuators, closed loop, and a Monte Carlo of model errors (docs/execution.md):
the plan and its command grid (`plan`), the position servo (`servo_loop`), the constrained dynamics' Jacobians
(`linearise`) and the time-varying LQR on them (`lqr`), the error model (`errors`), the batch simulation
(`rollout`), each sample's verdict (`outcome`), the samples on Dask (`monte_carlo`) and the stage a run calls
(`stage`)."""
