# The reference success map of the paper's section 6.1 on this cell: naive sampling of the two
# phi slices of the paper's Figure 5 (phi = 0 and 11.25 deg) of the paper grid (35 x 23 points
# each, 1610 in all), 20 episodes per point (32 200 in all; the paper used 100 over the whole
# grid, which costs ~5x the time here). docs/paper_reproduction.md uses it as the reference
# that the learners' candidates are judged against.
#   python -m pih_drake.study naive --config paper_map --out runs/paper-map
# Repetition-major: a stopped run (resume it with --resume) covers every point evenly, and
# --repeats with --resume is not allowed, so a longer map is a new run with a larger repeats.
name: paper-map
naive:
  repeats: 20
  slices: {phi_deg: [0.0, 11.25]}
simulator:
  episode_timeout_s: 120
execution:
  workers: 2
