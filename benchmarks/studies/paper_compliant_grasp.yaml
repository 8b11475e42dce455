# The paper study (studies/paper.yaml) with the default cell's compliant grasp and none of the
# model's unknowns drawn: between the fixed model (paper_fixed_model.yaml) and the defaults,
# so that the cost of each addition is measured on its own (BENCHMARKS.md, "Studies"):
#   python -m pih_drake.study learn --config benchmarks/studies/paper_compliant_grasp.yaml
name: paper-compliant-grasp
simulator:
  uncertainty: {mode: nominal}
execution:
  workers: 2
