# The fidelity benchmark's converged reference (laid over the default cell): margin 0 (the
# default) at half the default's step, 0.5 ms, on half its pipe mesh, the 0.25 mm resolution
# hint (benchmarks/bench_fidelity.py's m0_05ms_res025; docs/simulation.md, "At margin 0:
# convergence in the step and the mesh"). About 3x the default's CPU per episode.
contact:
  pipe: {resolution_hint_m: 0.00025}
sim:
  time_step_s: 0.0005
