# Steady slewing and lowering under a settled 10 m/s side wind (tangential at the load:
# 0.5 * 1.2 kg/m^3 * 10^2 * 4 m^2 * 1.2 drag = 288 N), hit by a 1-cosine gust of 650 N
# lasting one pendulum period, closed loop by real-time iteration (weights as mpc_gust.yaml).
#
# The wind has blown since long before the run (plant.wind.settled): the plant starts on its
# own steady motion under it, leaning -F_t/(m g) = -14.7 mrad and slewing 3.3 % faster than in
# calm air (the wind's torque on the column eases the V/f drive). The controller is not told
# of the wind (its estimate starts at 0). The gust lasts 9 s, one pendulum period at u = 20 m:
# of all 1-cosine durations about the one that leaves the largest free swing (pi/2 times the
# gust's static lean on an undamped pendulum; the most, 1.63, at 0.8-0.9 of a period). The
# residual is measured over the run's last third (from 20 s, 6 s after the gust) about the
# plant's steady motion under the steady wind.
#
# Until 2026-12-20 this scenario was the start-up under the wind with the gust at 8 s: there
# the V/f drive's slip slope damps the tangential swing itself (sway mode zeta 0.48, an e-fold
# in 3.2 s), so by the start-up's end (7 s after the gust) the open loop had 1.5 mrad left.
extends: mpc_gust.yaml
name: mpc_sidewind
description: >
  Steady slewing under a settled 288 N side wind, a 650 N gust lasting one pendulum period.

plant:
  wind:
    tangential: 288    # N
    settled: true
    gust_tangential:
      peak: 650        # N
      start: 5         # s
      duration: 9      # s, one pendulum period at u = 20 m
  seed: 3
