# The paper's boom crane: simultaneous start-up of slewing and lowering, both motors
# started direct-on-line (Loveikin et al., "Dynamic analysis of the joint movement of the
# hoisting and slewing mechanisms of a boom crane", section "initial data" and eq. 36).
# SI units throughout; angles in radians. Every interpretation of the paper is noted here.
name: paper_startup
description: >
  Paper's crane, slewing and lowering started together, direct-on-line Kloss motors.

crane:
  I1: 71626.115      # kg m^2, slewing drive reduced to the column axis
  I2: 1249.93        # kg m^2, hoist drive reduced to the drum axis
  I3: 4920738.85     # kg m^2, slewing part about its axis
  C1: 6626669.045    # N m/rad, slewing transmission
  # The paper prints C2 in (N m)/rad, but P = C2 (n u - beta r)^2 / 2 with (n u - beta r) a
  # length makes it N/m (a rope stiffness); the number is used as printed.
  C2: 150796         # N/m
  b1: 1.0e+5         # N m s/rad (paper prints "N m/(m/s)" for all three dampings)
  b2: 1.5e+5         # N s/m, with R = b2 (n u_dot - beta_dot r)^2 / 2
  b: 2.1e+5          # N m s/rad, load suspension, R = b nu_dot^2 / 2
  m: 2000            # kg
  z: 40              # m, outreach (x = z = 40 m in eq. 36)
  r: 0.25            # m, drum radius (printed as r_b)
  n: 4               # tackle multiplicity
  g: 9.81            # m/s^2
  # M0 is not given in the paper. It is the only calibrated parameter: the value for which
  # the model's steady slewing speed equals the 0.07 rad/s the paper reports (its "maximum
  # speed in the slewing mechanism is 0.07 rad/s", reached as the steady value), i.e.
  # M0 = i1 eta1 M_Kloss(s = 1 - i1 * 0.07 / omega_01) with the slew motor's curve below.
  # tests/test_reproduction.py recomputes it from the model's steady state.
  M0: 35983          # N m at the column axis

model:
  # 'smooth' damps both sway components; 'paper' is R = b nu_dot^2 / 2 with |nu| regularised
  # (nu_eps = sqrt(nu^2 + eps^2)) because nu = 0 at the initial state. tests/test_model.py
  # shows the two give the same start-up to within a stated tolerance.
  sway_damping: smooth
  sway_regularisation: 1.0e-5   # rad (eps, used by 'paper' only; tests/test_simulate.py shows its effect)
  resistance: constant          # -M0 on the column, as in the paper's eq. (1)
  resistance_speed_scale: 1.0e-3

motors:
  slew:
    M_cr: 85          # N m at the motor shaft
    M_n: 36.8         # N m
    # The paper prints lambda1 = 2.8, but M_cr1/M_n1 = 2.31: the list is not self-consistent.
    # The critical slip s_cr = s_n (lambda + sqrt(lambda^2 - 1)) is computed with the printed
    # 2.8 (critical_slip_from: overload), because that is what the paper's own figures need:
    # with it the start-up reproduces the drive-speed swing -0.09..+0.07 rad/s and the drive
    # acceleration amplitude 1.5 rad/s^2 of Figs. 2a/3a; with M_cr/M_n = 2.31 the DOL start
    # locks into a drive-spring limit cycle for ~20 s (alpha_dot down to -0.115 rad/s), which
    # the paper does not show. Price of the choice: at the nominal slip this Kloss curve gives
    # 30.4 N m, not M_n = 36.8 N m (the loader warns about the mismatch).
    overload: 2.8
    critical_slip_from: overload
    i: 1355.2         # gear ratio (printed as u1)
    eta: 0.86
    omega_0: 104.67   # rad/s (1000 rpm class, 50 Hz)
    omega_n: 95.04    # rad/s
    f_n: 50           # Hz, rated supply frequency (not printed; European mains)
  hoist:
    M_cr: 487.5
    M_n: 195
    overload: 2.5     # equals M_cr/M_n here
    critical_slip_from: torque_ratio
    i: 116.56         # printed as u2
    eta: 0.85
    omega_0: 157      # rad/s (1500 rpm class, 50 Hz)
    omega_n: 153.86
    f_n: 50

initial:
  # Eq. (36) omits u(0); the initial data's "u = 20 m" is taken as u0. (36) also prints
  # "phi_dot = u0 4/r", a typo: with beta = u0 4/r = n u0/r already listed and phi_dot = 0
  # listed too, it is read as a repetition of beta's value. 'paper' is (36) as read this
  # way: at rest, alpha = M0/C1 (transmission preloaded), beta = n u0/r (rope unstretched).
  u0: 20              # m
  state: paper

simulation:
  t_end: 30           # s, the paper's plots run to 30 s
  # s, output grid; the hoist's 40 rad/s^2 peak lasts ~10 ms, 0.01 s would clip it to 26
  dt: 0.0025
  method: idas
  rtol: 1.0e-8
  atol: 1.0e-10

# The optimal start-up (cranectl optimize / compare). The issue asked for <= 15 s; with the
# elastic torque held to 85 kN m and the sway to 0.03 rad that is not reachable for this
# crane: the minimum time under those bounds (free final time, residual sway <= 1e-3 rad)
# is 16.75 s, 14.09 s without them (README, the lexicographic minimum-time table), so the
# start-up is given 20 s.
optimal:
  kind: startup
  final_time: 20        # s
  collocation:
    scheme: radau       # Radau IIA: stiffly accurate (the rope's overdamped mode is ~1 ms)
    degree: 3
    intervals: 100
  limits:
    slip_margin: 0.8          # stay on the stable Kloss branch, |slip| <= 0.8 s_cr
    torque_rate_slew: 2.0e+5  # N m/s at the column axis
    torque_rate_hoist: 2.0e+5 # N m/s at the drum
    frequency_rate: 20        # Hz/s
    frequency_max: 60         # Hz
    sway: 0.05                # rad
    slew_speed: 0.1           # rad/s
  weights:
    peak_torque: 1.0    # min-max of |M_el1|
    sway_rate: 1.0
    elastic: 1.0
    torque: 0.0
    smoothness: 0.01
