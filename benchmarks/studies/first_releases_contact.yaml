# The cell with the first releases' contact: both hydroelastic margins 0.1 mm, the pipe's
# 1 mm resolution hint, a 2 ms plant step. It is biased against the converged default
# (docs/simulation.md, "At margin 0: convergence in the step and the mesh": net +18 successes
# lost of 1260) and is kept for one purpose: to time the study's stopping rule and race at the
# cost per episode that issue 24's targets were set at (0.38 s against today's 0.67 s CPU).
# Read as a scenario file over models/default_scenario.yaml (what is not named is the default).
contact:
  pipe:
    margin_m: 1.0e-4
    resolution_hint_m: 0.001
  fitting:
    margin_m: 1.0e-4
sim:
  time_step_s: 0.002
