# The paper's start-up with the slewing motor on a speed-controlled (vector) converter: a PI
# loop on the motor speed (40 rad/s, damping 0.7: 4x the slewing transmission's elastic mode,
# 9.7 rad/s), torque limit 2 x M_n, the current loop a 2 ms lag (the defaults of
# motors.slew.speed_*; the rule is in cranectl/model/drives.py speed_loop_gains). The
# reference is a motor speed in the converter's Hz (omega_0 f / f_n; commands.csv gives it in
# rpm too): 50 Hz is the synchronous speed, so the column ends at 0.0772 rad/s, not the V/f
# drive's 0.070. The loop holds the motor speed, the column swings on the transmission
# spring behind it: the tangential sway mode loses the V/f slip's damping (0.594 rad/s,
# zeta 0.12 instead of 0.643, 0.48), and the shapers are designed on that mode.
extends: paper_startup.yaml
name: paper_startup_speed
motors:
  slew:
    control: speed
