# The paper's study (Sorensen et al., ICINCO 2016, section 6.1): KDE online learning on the
# 35 x 23 x 5 grid, 3000 iterations, then 10 candidates re-sampled 500 times each. The KDE
# bandwidth is re-selected online by CV (pih_drake's default, docs/compare_learners.md); add
# --bandwidth-selection fixed to run the paper's method exactly.
# Run it with:  python -m pih_drake.study learn            (this file is the default)
# Every key is optional; the values below are the defaults unless marked otherwise.
name: paper
seed: 0
iterations: 3000                 # simulations the learner gets (paper: 3000 with KDE)

grid:                            # paper section 5.3.2: 1.5 kernel SDs between points
  axes:
    - {name: x_mm, lo: -5.0, hi: 5.0, steps: 35}
    - {name: theta_deg, lo: 0.0, hi: 30.0, steps: 23}
    - {name: phi_deg, lo: 0.0, hi: 45.0, steps: 5}
  fixed: {y_mm: 10.0}            # rotation point 10 mm behind the end face

learner:
  representation: kde            # kde | wilson | naive | wilson_kde | adaptive
  bandwidth: [0.20, 0.93, 8.18]  # kernel SDs in mm, deg, deg (paper equation 11); the start value
  bandwidth_selection: online_cv # re-selected by CV on the learner's own outcomes after
  cv_first: 500                  #   500, 1000, 2000 ...; fixed = the paper's method exactly
  selection: weighted            # weighted (paper) | batch_aware (many workers; with fixed only)
  z: 1.96                        # 95 % intervals
  batch_size: null               # points per learner round; null = 2 x workers (frozen at start)
  lookahead: 1                   # 1: next round queued while one runs (busy workers); 0: strict
  rolling_window: 150            # the paper's Figure 4 success rate window
  checkpoint_every: 10           # batches between learner checkpoints

simulator:
  backend: drake                 # drake (the physics) | surrogate (analytic, for tests)
  scenario: null                 # cell scenario YAML; null = models/default_scenario.yaml
  perturbation: {sigma_mm: 0.35, max_mm: 0.49}   # grasp offset per episode (DESIGN.md)
  max_retries: 2                 # retries of an episode whose worker process died
  episode_timeout_s: 120         # an episode taking longer is a failure (reason timeout)

execution:
  executor: local                # local | dask | inline
  workers: 2                     # local worker processes (this machine has 2 cores)
  scheduler: null                # tcp://HOST:8786 with executor dask

resample: {candidates: 10, repeats: 500}       # paper Table 1
naive: {repeats: 100, batch_size: 64}          # the 100 x 4025 baseline (naive command)
bandwidth: {repetitions: 5, samples: 5000}     # cross-validation samples (bandwidth command)
report: {replays: true, bad_points: 3}
output: {root: runs}             # runs/<name>-<command>-<UTC time>/ unless --out is given
