# UR5e (e-Series) arm model for pih_drake (kinematics, export, the simulated cell).
# Sources (Universal Robots' published values, as carried by UR's own ROS 2 description,
# github.com/UniversalRobots/Universal_Robots_ROS2_Description, commit 2221ec0, config/ARM/):
#   dh: default_kinematics.yaml (the nominal, uncalibrated table of UR's "DH parameters for
#       calculations of kinematics and dynamics" article); standard DH, theta_i = q_i.
#   limits: joint_limits.yaml (from the arm's user manual; ROS halves the elbow to +-180 deg for
#       its planners, the controller allows +-360 deg on every joint, as here).
#   links: physical_parameters.yaml masses; centres of mass converted back to DH frame i (the
#       "model" values its comments name, which are those of UR's DH article).
# Units: metres, radians, seconds, kilograms, N m.
# Simulated by models/ur5e.urdf, written from this file by pih_drake.cell.arm_urdf.
model: UR5e
series: e-Series
controller_rate_hz: 500.0
urdf: ur5e.urdf
max_payload_kg: 5.0
reach_m: 0.85
dh:
  d_m: [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996]
  a_m: [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0]
  alpha_rad: [1.570796326794897, 0.0, 0.0, 1.570796326794897, -1.570796326794897, 0.0]
limits:
  position_lower_rad: [-6.283185307179586, -6.283185307179586, -6.283185307179586, -6.283185307179586, -6.283185307179586, -6.283185307179586]
  position_upper_rad: [6.283185307179586, 6.283185307179586, 6.283185307179586, 6.283185307179586, 6.283185307179586, 6.283185307179586]
  velocity_rad_s: [3.141592653589793, 3.141592653589793, 3.141592653589793, 3.141592653589793, 3.141592653589793, 3.141592653589793]  # 180 deg/s
  effort_Nm: [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
links:
  mass_kg: [3.761, 8.058, 2.846, 1.37, 1.3, 0.365]
  com_m:  # in DH frame i
  - [0.0, -0.02561, 0.00193]
  - [0.2125, 0.0, 0.11336]
  - [0.15, 0.0, 0.0265]
  - [0.0, -0.0018, 0.01634]
  - [0.0, 0.0018, 0.01634]
  - [0.0, 0.0, -0.001159]
