# A working cycle of the paper's crane: from rest, slew by 1 rad while lowering the load by
# 1.5 m, and come to rest with the load calm.
extends: paper_startup.yaml
name: slew_cycle
description: >
  Rest-to-rest slew of 1 rad with 1.5 m of lowering, paper's crane.

model:
  resistance: smooth_sign   # see paper_braking.yaml
  resistance_speed_scale: 1.0e-3

initial:
  u0: 20
  state: static             # at rest, the rope carrying the load

simulation:
  t_end: 40

optimal:
  kind: cycle
  final_time: 30
  free_final_time: false    # true: minimum time subject to optimal.residual_sway
  min_final_time: 10
  residual_sway: 1.0e-3
  target:
    slew_angle: 1.0         # rad
    lowering: 1.5           # m (at most 0.084 m/s at 50 Hz)
