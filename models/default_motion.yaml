# Motion defaults of the three-movement insertion (pih_drake.trajectory.MotionTiming).
# Units: metres, seconds, degrees. Linear limits apply to the pipe end-face centre;
# angular limits to the rotation of movement 2. Brisk but comfortable for a UR5, and short
# so the simulated contact phase stays short (see docs/trajectory.md).
approach_distance_m: 0.015     # leading rim point this far in front of the entry face at the start
insertion_depth_m: 0.015       # end-face centre past the entry face at the end (bore 20 mm)
linear_speed_m_s: 0.03         # movement 1 (and the end-face centre in movement 2)
insertion_speed_m_s: 0.025     # movement 3
linear_accel_m_s2: 0.5
angular_speed_deg_s: 45.0      # movement 2
angular_accel_deg_s2: 360.0
profile: trapezoid             # or quintic (minimum jerk)
