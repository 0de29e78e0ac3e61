# The paper's start-up under a steady 10 m/s side wind (tangential at the load: 0.5 * 1.2
# kg/m^3 * 10^2 * 4 m^2 * 1.2 drag = 288 N) with a 1-cosine gust of 650 N on top at 8 s
# (during the start-up), closed loop by real-time iteration. The open-loop optimal commands are
# designed on the calm nominal crane: they cannot know the wind.
extends: mpc_startup.yaml
name: mpc_sidewind
description: >
  Start-up under a steady 288 N side wind and a 650 N gust, real-time iteration (control model).

plant:
  crane:
    m: null
    M0: null
  wind:
    tangential: 288
    gust_tangential:
      peak: 650
      start: 8
      duration: 5
  seed: 3

mpc:
  solver: rti
  t_end: 45
  # The gust's swing about the lean weighted as in mpc_gust.yaml (measured with the start-up's
  # weights: 2.46 mrad tangential about the lean after the start-up; with these: 0.91).
  weights:
    speed: 0.01
    sway: 2
