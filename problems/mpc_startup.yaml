# Closed-loop start-up: the paper's start-up tracked by the MPC on the nominal model, run on
# a plant whose load is 30 % heavier and whose slewing resistance M0 is 20 % lower than the
# controller believes (the open-loop optimal commands are designed on the nominal model).
extends: paper_startup.yaml
name: mpc_startup
description: >
  Paper's start-up, closed loop (EKF + MPC) on a mismatched plant (+30 % m, -20 % M0).

plant:
  crane:
    m: 2600            # kg, +30 % of the controller's 2000
    M0: 28786.4        # N m, -20 % of the controller's 35983
  seed: 1

mpc:
  solver: rti          # real-time iteration on the control model (ipopt: the reference MPC)
  track: optimal       # the open-loop optimal start-up (solved on the nominal model)
  t_end: 40            # s: the 20 s start-up and two pendulum periods of hold
  sample_time: 0.2     # s
  horizon: 10          # s, > one pendulum period (9.0 s at u = 20 m, 9.8 s at 24 m)
  intervals: 50         # h = 0.2 s: one interval per sample (the real-time MPC checks it)
  degree: 2
  compile: true        # C derivatives (first run compiles ~1 min, later runs load them)
