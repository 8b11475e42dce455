# The paper study (studies/paper.yaml) on the fixed model of every run before the real-cell
# defaults: the pipe welded to the gripper and none of the model's unknowns drawn. Its rows
# are those of that model, seed for seed (docs/cell.md, "The model's unknowns"):
#   python -m pih_drake.study learn --config benchmarks/studies/paper_fixed_model.yaml
name: paper-fixed-model
simulator:
  grasp: weld
  uncertainty: {mode: nominal}
execution:
  workers: 2
