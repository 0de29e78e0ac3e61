# The paper's start-up with one set of converter commands for several cranes: the rope
# 20 % shorter or longer and the load 30 % lighter or heavier than the nominal, and the
# slewing motor's critical slip 20 % off. The rope-and-load scenario cranes lie on the
# diagonal (shorter and lighter, nominal, longer and heavier), the slip ones on an axis;
# every one of them must end calm under the same commands: the nominal crane on its steady
# motion, each with a residual sway amplitude of at most 0.26 mrad (the collocation model's
# estimate at 20 s), and each scenario crane's column-speed error at 20 s held to what leaves
# half of that as sway (optimal/terminal.py: its column still settles after 20 s). The bound
# is what holds the re-simulated residual over slip -20 … +20 % below 0.25 mrad: with 0.3
# the estimate let 0.27 through at +20 % slip, with 0.27 0.254 (README, robustness).
extends: paper_startup.yaml
name: paper_startup_robust
optimal:
  residual_sway: 2.6e-4
  robust:
    rope_length: [-0.2, 0.2]
    mass: [-0.3, 0.3]
    scenarios: 3
    # The slewing motor's critical slip (its rotor resistance, which moves about ±20 %
    # between a cold and a hot motor) 20 % lower or higher: its own axis of scenario cranes
    # (nominal rope and load), each started from the paper's initial state under the
    # nominal initial references, as `cranectl robustness --slip-error` runs them.
    slip: [-0.2, 0.2]
