# An operator's slewing cycle from rest: the joystick commands 0.05 rad/s of slewing and
# 0.05 m/s of lowering at t = 2 s, and a stop of both at t = 24 s; the MPC shapes the
# converter references so the load follows without swinging.
extends: paper_startup.yaml
name: mpc_operator
description: >
  Operator's joystick cycle (accelerate, slew, stop, with lowering), closed loop.

model:
  # The column comes to rest: resistance -M0 tanh(phi_dot / w) vanishes at standstill.
  resistance: smooth_sign
  resistance_speed_scale: 1.0e-3

initial:
  u0: 20
  state: static

plant:
  seed: 3

mpc:
  solver: rti          # real-time iteration on the control model (ipopt: the reference MPC)
  track: operator
  t_end: 45
  sample_time: 0.2
  horizon: 10
  intervals: 50        # h = 0.2 s: one interval per sample (the real-time MPC checks it)
  degree: 2
  compile: true
  # The sway weighted ten times the default: with 0.1 the crane swung 20 mrad while it
  # accelerated and 47 mrad while it stopped, calm 9.8 s and 10.5 s after reaching each
  # speed (one period is 9.0 s); with 1: 3.7 s and 4.9 s (measured, --no-realtime).
  weights:
    sway: 1
  operator:
    slew: {0: 0.0, 2: 0.05, 24: 0.0}     # rad/s from each time on
    hoist: {0: 0.0, 2: 0.05, 24: 0.0}    # m/s lowering from each time on
