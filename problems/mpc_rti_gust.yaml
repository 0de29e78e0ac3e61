# The tangential gust of mpc_gust.yaml under the real-time iteration on the control model
# (interval = sample time: 50 intervals of 0.2 s over the 10 s horizon). The speed term is
# lighter and the sway angle's deviation from its steady lean (-F_t/(m g) from the wind
# estimate) is weighted: with sway-rate terms alone the controller held a quasi-static
# deflection after the gust (recovery 10.4 s against 14.7 s open loop).
extends: mpc_gust.yaml
name: mpc_rti_gust
description: >
  Tangential 650 N gust in steady slewing, closed loop by real-time iteration (control model).

mpc:
  solver: rti
  weights:
    speed: 0.01
    sway: 2
