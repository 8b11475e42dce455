# Episode simulator settings (pih_drake.sim.SimSettings). Units: metres, seconds, newtons.
# docs/simulation.md explains each number and the evidence behind it.
success_depth_m: 0.010    # success: end-face centre at least 10 mm past the entry face
stop_at_success: true     # stop once the success depth is reached in movement 3 (certain)
jam_lag_m: 0.0005         # jammed: the TCP lags its command by more than this ...
jam_timeout_s: 0.06       # ... for this long without interruption
force_limit_N: 150.0      # excessive force: contact force on the pipe (mean over the window)
force_window_s: 0.01      #   averaging window of that force (impacts last a step or two)
settle_s: 0.1             # simulated after the path ends before the outcome is judged
max_wall_s: 60.0          # a single episode taking longer is a sim_error (runaway solver)
time_step_s: null         # null: the scenario's sim.time_step_s
motion: null              # null: models/default_motion.yaml (trajectory timing)
record_fps: 30.0          # frame rate of Meshcat replays
# Cheaper episodes with the same outcomes (docs/simulation.md, "Cost and speed"; benchmarks/bench_fidelity.py):
start_clearance_m: 0.0005 # skip the free approach: start where this pipe (its actual grasp offset)
                          #   inflated by 0.5 mm (> the scenario's contact margins) could first touch
early_success_depth_m: 0.0005 # certain once the whole end face is 0.5 mm past the entry face,
                              #   inside the bore, while the arm keeps up (in any movement; no
                              #   failure of the 1260 fidelity pairs got its whole end face
                              #   more than 0.028 mm past it, measured with the earlier
                              #   0.1 mm margins at 2 ms; their force-free overlaps of up to
                              #   0.066 mm came from the margin band's negative pressure)
early_success_force_share: 0.5 # ... and the contact force (window mean) is at most half the
                              #   force limit: wedged movement-1 failures get their whole end
                              #   face 0.48 mm in at 130-155 N (bench_fidelity early-check)
penetration_every: 10     # the penetration diagnostic (a Python loop) every 10th step
early_rules_stop: true    # the early and the calm rule stop the episode (false: only watched)
deep_success_depth_m: 0.001 # the calm rule (null: off): from movement 2, the centre 1 mm deep
deep_success_force_N: 20.0 #   (plus the chamfer) in the bore, <= 20 N of contact force for 10
deep_success_steps: 10     #   steps in a row, the arm keeping up, rotated >= 1 deg towards the
deep_success_rotated_deg: 1.0 # bore axis; no false success in 1000 logged failures at either
                              # physics (bench_fidelity early-check --model defaults)
collision_crop: true      # the bore collides through the triangles the pipe can reach
# The robot's own stop (docs/cell.md, "The arm's limits and its own stop"): the TCP force estimated from the joint
# torques, beside the contact-force stop above. null: off.
tcp_force_limit_N: null
tcp_force_filter_s: 0.008 # first-order low-pass: a guess (one CB3 control period, 125 Hz)
# The model's unknowns, drawn per episode when mode is drawn (pih_drake.sim.uncertainty;
# docs/cell.md, "The model's unknowns" gives each range's source). nominal: the fixed model.
uncertainty:
  mode: drawn
  mu: [0.19, 0.51]                 # brass on steel, greasy 0.19 to clean and dry 0.51
  grasp_stiffness_scale: [0.5, 2.0]  # a guess (unmeasured pads)
  grasp_slip_scale: [0.5, 1.5]       # a guess (grip force setting x pad friction)
  grasp_tilt_deg: [-0.5, 0.5]        # a guess (issue 35: 0.5 deg moves the end face 0.6 mm)
  grasp_axial_mm: [-1.0, 1.0]        # a guess
  spring_stiffness_scale: [0.8, 1.2] # a guess (+-20 % spring rate)
  hole_x_mm: [-0.1, 0.1]             # UR5 pose repeatability +-0.1 mm (the taught pose)
  hole_y_mm: [-0.1, 0.1]
  hole_tilt_x_deg: [-0.25, 0.25]     # a guess
  hole_tilt_y_deg: [-0.25, 0.25]
# Decisive episodes again at the converged reference's physics (pih_drake.sim.decisive;
# docs/simulation.md, "Decisive episodes"): an excessive-force failure, or a success whose peak
# came within band_share of the force limit. null: off. 0.1 re-runs 25 of the paper study's
# 1472 episodes and costs 4.9 % of its CPU (python -m benchmarks.bench_decisive).
decisive:
  band_share: 0.1
  time_step_s: 0.0005       # the reference's step (m0_05ms_res025)
  resolution_hint_m: 0.00025 # the reference's pipe mesh hint
