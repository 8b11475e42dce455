# The default pih_drake cell. Units: metres, degrees, SI.
# Frames: W world (z up), B UR5 base (DH frame 0), F flange (DH frame 6), T tool centre
# point, P pipe end face (+z out of the end face), H hole entry (+z out of the bore, +x up).
# pih_drake.cell builds the Drake diagram from this file (docs/cell.md explains each number).
# The arm (models/arms/<arm>.yaml): ur5 (CB3), ur5e, ur10e, ur3e (e-Series).
arm: ur5
pipe:
  radius_m: 0.006
  length_m: 0.120
  mass_kg: 0.033          # steel tube, 1 mm wall
fitting:
  bore_radius_m: 0.0064
  bore_depth_m: 0.020     # blind bore
  chamfer_m: 0.0
  bore_sides: 64          # bore polygon; its flats are at bore_radius_m
  outer_across_flats_m: 0.030
  floor_m: 0.006          # material behind the bore bottom
  mass_kg: 0.15           # fitting + carriage (moves on the slide)
poses:
  X_WB: {translation: [0.0, 0.0, 0.0], rpy_deg: [0.0, 0.0, 0.0]}
  # Bore axis horizontal, pointing back at the robot (z_H = -x_W), x_H = world up.
  X_WH: {translation: [0.65, 0.0, 0.20], rpy_deg: [0.0, -90.0, 0.0]}
  # TCP = centre of the closed 2F-85 pads, 150 mm from the flange.
  X_FT: {translation: [0.0, 0.0, 0.15], rpy_deg: [0.0, 0.0, 0.0]}
  # Pipe along the TCP z axis, end face 70 mm past the TCP; x_P = y_T so that with the
  # trajectory's x_P = x_H (up) the fingers close horizontally.
  X_TP: {translation: [0.0, 0.0, 0.07], rpy_deg: [0.0, 0.0, 90.0]}
  table_top_z_m: 0.0
  table_xy_m: [0.25, 0.0]   # centre of the table top (visual only)
feeder:
  spring_stiffness_N_m: 400.0
  spring_preload_N: 1.0   # spring force at the lower stop (pulls down, as gravity)
  damping_N_s_m: 10.0
  travel_m: 0.010
gripper:
  grasp_width_m: null     # null: the pipe's diameter
  # weld: the pipe is welded to the gripper (the grasp offset joints locked). A mapping
  # ({} = the guessed defaults of pih_drake.cell.scenario.GraspConfig) holds it by friction
  # on PD-driven axial and pivot joints (docs/cell.md, "The compliant grasp").
  grasp: {}
contact:
  model: hydroelastic_with_fallback
  # SAP-family solver with the lagged (Hunt-Crossley) approximation: with a margin, plain
  # "sap" stopped the pipe short of surfaces it should slide past (docs/simulation.md).
  discrete_approximation: lagged
  pipe:                   # compliant hydroelastic
    # Not a Young's modulus: the pressure field's value at the pipe's axis (it rises from 0
    # at the surface), i.e. a stiffness of E / radius per unit of penetration depth, chosen so
    # that penetrations stay at micrometres and square edges act square (docs/simulation.md).
    hydroelastic_modulus_Pa: 1.0e+11
    # 0.5 mm: a 76-gon section (Drake: ceil(2 pi r / hint) vertices). The convergence of
    # docs/simulation.md: with the 1 ms step it agrees with the converged reference (0.5 ms,
    # 0.25 mm) on 1253 of 1260 fidelity pairs, net +3; against 0.25 mm alone it gains 7 (6 at
    # the 150 N stop). The 1 mm hint lost successes against 0.5 mm (net +6 on the first set), and
    # enlarging the 1 mm pipe to the 38-gon's mean width made it worse (net +12).
    resolution_hint_m: 0.0005
    radius_compensation: none          # or mean_width (docs/simulation.md, "At margin 0")
    hunt_crossley_dissipation_s_m: 5.0
    # No margin: a margin makes the square edges act as a chamfer of its size and moves the
    # success region (docs/simulation.md); at margin 0 the step must be 1 ms (sim.time_step_s).
    margin_m: 0.0
    mu_static: 0.3
    mu_dynamic: 0.3
  fitting:                # rigid hydroelastic (hydroelastic_modulus_Pa: null)
    hydroelastic_modulus_Pa: null
    resolution_hint_m: null
    radius_compensation: none           # the bore mesh sets its own polygon (fitting.bore_sides)
    hunt_crossley_dissipation_s_m: 5.0
    margin_m: 0.0
    mu_static: 0.3
    mu_dynamic: 0.3
  point_stiffness_N_m: 1.0e+5
sim:
  # 1 ms: at margin 0, 2 ms lets a step of travel overshoot into the entry edge
  # (docs/simulation.md, "Contact model and calibration").
  time_step_s: 0.001
  gravity_compensation: true
models:
  directives: cell.dmd.yaml
  home_q_deg: [180.0, -60.0, 110.0, -50.0, 90.0, 0.0]
