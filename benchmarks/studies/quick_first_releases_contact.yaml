# The quick study (studies/quick.yaml, the same keys) with the first releases' contact
# (benchmarks/studies/first_releases_contact.yaml): the stopping issue's 1-minute target.
# Run it from the repository's root:
#   python -m pih_drake.study learn --config benchmarks/studies/quick_first_releases_contact.yaml
name: quick-first-releases-contact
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
simulator:
  grasp: weld                 # the fixed model these runs had: the weld, nothing drawn
  uncertainty: {mode: nominal}
  episode_timeout_s: 60
  scenario: benchmarks/studies/first_releases_contact.yaml
resample: {candidates: 5, target: 0.95, max_per_candidate: 100, batch: 10}
