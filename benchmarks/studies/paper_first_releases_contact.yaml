# The paper study (studies/paper.yaml: its defaults, the stopping rule and the sequential
# race) with the first releases' contact (benchmarks/studies/first_releases_contact.yaml):
# the study the stopping issue's targets (1600 simulations, 6 min on 2 idle cores) were set
# for. Run it from the repository's root (the scenario path is relative to it):
#   python -m pih_drake.study learn --config benchmarks/studies/paper_first_releases_contact.yaml
name: paper-first-releases-contact
simulator:
  grasp: weld                 # the fixed model these runs had: the weld, nothing drawn
  uncertainty: {mode: nominal}
  episode_timeout_s: 120
  scenario: benchmarks/studies/first_releases_contact.yaml
execution:
  workers: 2
