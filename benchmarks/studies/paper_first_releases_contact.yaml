# The paper study (studies/paper.yaml, the default study: stopping rule and sequential race)
# on the first releases' contact (first_releases_contact.yaml beside this file): the study's
# time at the cost per episode issue 24's targets were set at. Run from the repository root:
#   python -m pih_drake.study learn --config benchmarks/studies/paper_first_releases_contact.yaml
name: paper_first_releases_contact
simulator:
  episode_timeout_s: 120
  scenario: benchmarks/studies/first_releases_contact.yaml
execution:
  workers: 2
