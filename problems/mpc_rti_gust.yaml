# The tangential gust of mpc_gust.yaml, by the real-time iteration on the control model
# (interval = sample time: 50 intervals of 0.2 s over the 10 s horizon). Since the RTI became
# every mpc_* scenario's default this is mpc_gust.yaml itself, kept under its old name (the
# benchmarks and the acados peer run it); `--set mpc.solver=ipopt` gives the reference MPC.
extends: mpc_gust.yaml
name: mpc_rti_gust
description: >
  Tangential 650 N gust in steady slewing, closed loop by real-time iteration (control model).
