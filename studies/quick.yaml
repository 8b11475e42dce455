# A first-contact study that ends with a certified parameter set: 2 min (117 s, 326
# simulations) on the idle 2-core machine with today's defaults and the stopping rule
# (BENCHMARKS.md, "Studies" and "The learning stopping rule"; a loaded machine doubles it or more).
#   python -m pih_drake.study learn --config quick        (or --config studies/quick.yaml)
# Why these numbers (measured: BENCHMARKS.md, "Studies"):
# - grid: the phi = 0 slice of the paper's grid at the paper's spacing, 35 x 23 = 805 points.
#   The success region is only 0.6-0.9 mm wide in x at the good tilts, so x keeps the paper's
#   0.29 mm; phi = 0 is where this cell (docs/simulation.md, "The success map") and the paper
#   find their best insertions, and leaving phi out makes 400 iterations enough (with phi,
#   400 iterations ended at 66 % rolling success and no candidate above 97 %);
#   `python -m pih_drake.study learn` searches all five phi values;
# - learner: the default (KDE elimination, bandwidth re-selected online by CV), starting at
#   the paper's bandwidth in x and theta (equation 11) and re-selecting from 200 outcomes on
#   (cv_first; the default 500 would never be reached in 400 iterations): with the paper's
#   fixed bandwidth the same study ended with a 28/30, uncertified choice, with the CV
#   bandwidth with x = -0.29 mm, theta = 28.6 deg certified at 82/82 (one seed each, the
#   simulator's first speed settings); today: x = -0.88 mm, theta = 28.6 deg, 82/82;
# - re-sampling: sequential, certifying 95 % (the leader needs 72 fresh successes in a row),
#   at most 100 episodes per candidate;
# - learn.stop: the default rule (docs/study.md, "When learning stops") with a floor of 200
#   and a check every 50, scaled to this 805-point grid and 400-iteration cap (the default
#   floor of 600 would never be reached): learning ends once the top 3 candidates agree over
#   two checks and the leader is within reach of 95 % and settled, its half-width at most
#   3 x (1 - 0.95) = 0.15 (the default max_half_width, scaled with the target; a fixed 0.03
#   kept this study at its 400 cap, the leader staying at +-0.05-0.08 after the bandwidth
#   re-selection at 200). Measured (Drake, seed 0, today's defaults, BENCHMARKS.md): learning
#   stops at the check at 200 (204 told), the race certifies x = -0.88 mm, theta = 28.6 deg
#   at 82/82 (20 of 20 in the reference map); 326 simulations in all (the first releases'
#   fixed budget: 522).
name: quick
iterations: 400
grid:
  axes:
    - {name: x_mm, lo: -5.0, hi: 5.0, steps: 35}
    - {name: theta_deg, lo: 0.0, hi: 30.0, steps: 23}
  fixed: {phi_deg: 0.0, y_mm: 10.0}
learner:
  bandwidth: [0.20, 0.93]
  cv_first: 200
learn:
  stop: {floor: 200, every: 50}
execution: {workers: 2}
simulator: {episode_timeout_s: 60}
resample: {candidates: 5, target: 0.95, max_per_candidate: 100, batch: 10}
