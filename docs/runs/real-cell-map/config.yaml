# Resolved config of a pih_drake naive run (python -m pih_drake.study).
name: paper-map
seed: 0
iterations: 3000
grid:
  axes:
  - name: x_mm
    lo: -5.0
    hi: 5.0
    steps: 35
  - name: theta_deg
    lo: 0.0
    hi: 30.0
    steps: 23
  - name: phi_deg
    lo: 0.0
    hi: 45.0
    steps: 5
  fixed:
    y_mm: 10.0
learner:
  representation: kde
  bandwidth:
  - 0.2
  - 0.93
  - 8.18
  bandwidth_selection: online_cv
  cv_first: 500
  adaptive_scales:
  - 0.5
  - 1.0
  selection: weighted
  z: 1.96
  batch_size: 4
  lookahead: 1
  rolling_window: 150
  checkpoint_every: 10
learn:
  stop:
    kind: stable
    floor: 600
    every: 100
    window: 2
    top: 3
    drift: 2
    target: 0.99
    max_half_width: null
    slack: 0.01
    candidates: 10
simulator:
  backend: drake
  scenario: null
  perturbation:
    sigma_mm: 0.35
    rule: per_axis_sigma
    max_mm: 0.49
    bound_sigma: 1.0
  surrogate:
    cost_s: 0.0
  force_limit_N: null
  max_retries: 2
  episode_timeout_s: 120.0
  uncertainty:
    mode: drawn
    mu:
    - 0.19
    - 0.51
    grasp_stiffness_scale:
    - 0.5
    - 2.0
    grasp_slip_scale:
    - 0.5
    - 1.5
    grasp_tilt_deg:
    - -0.5
    - 0.5
    grasp_axial_mm:
    - -1.0
    - 1.0
    spring_stiffness_scale:
    - 0.8
    - 1.2
    hole_x_mm:
    - -0.1
    - 0.1
    hole_y_mm:
    - -0.1
    - 0.1
    hole_tilt_x_deg:
    - -0.25
    - 0.25
    hole_tilt_y_deg:
    - -0.25
    - 0.25
  grasp: scenario
execution:
  executor: local
  workers: 2
  scheduler: null
  batch_per_worker: 4
  min_batch: 8
naive:
  repeats: 20
  points: null
  slices:
    phi_deg:
    - 0.0
    - 11.25
  batch_size: 64
  stop_after_failures: 2
resample:
  candidates: 10
  mode: sequential
  repeats: 500
  target: 0.99
  confidence: 0.95
  max_per_candidate: 500
  batch: 10
  attempts: 2
  entry: lazy
  confirm_batch: 8
bandwidth:
  repetitions: 5
  samples: 5000
report:
  replays: true
  bad_points: 3
output:
  root: runs
  run_dir: runs/real-cell-map
