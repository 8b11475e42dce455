# The paper study (studies/paper.yaml: its defaults, the stopping rule and the sequential
# race) at the converged reference's physics (benchmarks/studies/reference_contact.yaml): does
# the certified set move when the step and the mesh are halved? Run it from the repository's
# root (the scenario path is relative to it):
#   python -m pih_drake.study learn --config benchmarks/studies/paper_reference_contact.yaml
name: paper-reference-contact
simulator:
  grasp: weld                 # the fixed model these runs had: the weld, nothing drawn
  uncertainty: {mode: nominal}
  episode_timeout_s: 120
  scenario: benchmarks/studies/reference_contact.yaml
execution:
  workers: 2
