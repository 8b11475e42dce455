# The contact model of the first releases (laid over the default cell): both hydroelastic
# margins 0.1 mm, the pipe's 1 mm resolution hint, the 2 ms step. It is the "today's contact
# model" of the stopping issue's time targets, kept to time a study at that cost per episode.
# Its answers are not converged: the margin acts like a 0.1 mm chamfer on the square edges
# (docs/simulation.md, "At margin 0: convergence in the step and the mesh"); bench_fidelity's
# m01_2ms is the same contact.
contact:
  pipe: {margin_m: 0.0001, resolution_hint_m: 0.001}
  fitting: {margin_m: 0.0001}
sim:
  time_step_s: 0.002
