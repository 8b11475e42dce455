# UR3e (e-Series) arm model for pih_drake (kinematics, export, the simulated cell).
# Sources (Universal Robots' published values, as carried by UR's own ROS 2 description,
# github.com/UniversalRobots/Universal_Robots_ROS2_Description, commit 2221ec0, config/ARM/):
#   dh: default_kinematics.yaml (the nominal, uncalibrated table of UR's "DH parameters for
#       calculations of kinematics and dynamics" article); standard DH, theta_i = q_i.
#   limits: joint_limits.yaml (from the arm's user manual; ROS halves the elbow to +-180 deg for
#       its planners, the controller allows +-360 deg on every joint, as here).
#   links: physical_parameters.yaml masses; centres of mass converted back to DH frame i (the
#       "model" values its comments name, which are those of UR's DH article).
# Units: metres, radians, seconds, kilograms, N m.
# Simulated by models/ur3e.urdf, written from this file by pih_drake.cell.arm_urdf.
model: UR3e
series: e-Series
controller_rate_hz: 500.0
urdf: ur3e.urdf
max_payload_kg: 3.0
reach_m: 0.5
dh:
  d_m: [0.15185, 0.0, 0.0, 0.13105, 0.08535, 0.0921]
  a_m: [0.0, -0.24355, -0.2132, 0.0, 0.0, 0.0]
  alpha_rad: [1.570796326794897, 0.0, 0.0, 1.570796326794897, -1.570796326794897, 0.0]
limits:
  position_lower_rad: [-6.283185307179586, -6.283185307179586, -6.283185307179586, -6.283185307179586, -6.283185307179586, -6.283185307179586]
  position_upper_rad: [6.283185307179586, 6.283185307179586, 6.283185307179586, 6.283185307179586, 6.283185307179586, 6.283185307179586]
  velocity_rad_s: [3.141592653589793, 3.141592653589793, 3.141592653589793, 6.283185307179586, 6.283185307179586, 6.283185307179586]  # 180 x3, 360 x3 deg/s
  effort_Nm: [54.0, 54.0, 28.0, 9.0, 9.0, 9.0]
  # (the UR3e's wrist 3 turns without limit; +-360 deg is kept here, as for the others)
links:
  mass_kg: [1.98, 3.4445, 1.437, 0.871, 0.805, 0.261]
  com_m:  # in DH frame i
  - [0.0, -0.02, 0.0]
  - [0.13, 0.0, 0.1157]
  - [0.05, 0.0, 0.0238]
  - [0.0, 0.0, 0.01]
  - [0.0, 0.0, 0.01]
  - [0.0, 0.0, -0.02]
