# Steady slewing and lowering hit by a tangential gust: 1-cosine, 650 N peak (the dynamic
# pressure of 15 m/s on a 4 m^2 load, 0.5 * 1.2 kg/m^3 * 15^2 * 4 * 1.2 drag), 5 s long.
extends: paper_startup.yaml
name: mpc_gust
description: >
  Paper's crane in steady slewing, tangential 1-cosine gust of 650 N for 5 s, closed loop.

initial:
  u0: 20
  state: steady

plant:
  wind:
    gust_tangential:
      peak: 650        # N
      start: 5         # s
      duration: 5      # s
  seed: 2

mpc:
  solver: rti          # real-time iteration on the control model (ipopt: the reference MPC)
  track: hold          # keep the steady slewing and lowering speeds
  t_end: 30
  sample_time: 0.2
  horizon: 10
  intervals: 50        # h = 0.2 s: one interval per sample (the real-time MPC checks it)
  degree: 2
  compile: true
  # The speed term light and the sway angle's deviation from its steady motion (the lean
  # under the estimated wind, :mod:`cranectl.control.steady`) weighted: with sway-rate
  # terms alone the controller held a quasi-static deflection after the gust.
  weights:
    speed: 0.01
    sway: 2
