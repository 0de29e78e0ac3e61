# Braking the paper's crane: from steady slewing (0.07 rad/s) and steady lowering to rest,
# the column stopping at a target angle with the load at rest under the boom tip.
extends: paper_startup.yaml
name: paper_braking
description: >
  Paper's crane braked from steady slewing and lowering to rest at a target slew angle.

model:
  # At rest a constant -M0 would turn the column backwards; friction-like resistance
  # vanishes at standstill: -M0 tanh(phi_dot / w), w = 1e-3 rad/s (0.14 % of 0.07 rad/s).
  resistance: smooth_sign
  resistance_speed_scale: 1.0e-3

initial:
  u0: 20
  state: steady         # steady slewing and lowering at the rated frequencies (equilibrium)

simulation:
  t_end: 30

optimal:
  kind: braking
  final_time: 15
  target:
    slew_angle: 0.55    # rad turned while braking (from phi = 0 at the start)
