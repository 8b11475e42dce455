# UR10e (e-Series) arm model for pih_drake (kinematics, export, the simulated cell).
# Sources (Universal Robots' published values, as carried by UR's own ROS 2 description,
# github.com/UniversalRobots/Universal_Robots_ROS2_Description, commit 2221ec0, config/ARM/):
#   dh: default_kinematics.yaml (the nominal, uncalibrated table of UR's "DH parameters for
#       calculations of kinematics and dynamics" article); standard DH, theta_i = q_i.
#   limits: joint_limits.yaml (from the arm's user manual; ROS halves the elbow to +-180 deg for
#       its planners, the controller allows +-360 deg on every joint, as here).
#   links: physical_parameters.yaml masses; centres of mass converted back to DH frame i (the
#       "model" values its comments name, which are those of UR's DH article).
# Units: metres, radians, seconds, kilograms, N m.
# Simulated by models/ur10e.urdf, written from this file by pih_drake.cell.arm_urdf.
model: UR10e
series: e-Series
controller_rate_hz: 500.0
urdf: ur10e.urdf
max_payload_kg: 12.5
reach_m: 1.3
dh:
  d_m: [0.1807, 0.0, 0.0, 0.17415, 0.11985, 0.11655]
  a_m: [0.0, -0.6127, -0.57155, 0.0, 0.0, 0.0]
  alpha_rad: [1.570796326794897, 0.0, 0.0, 1.570796326794897, -1.570796326794897, 0.0]
limits:
  position_lower_rad: [-6.283185307179586, -6.283185307179586, -6.283185307179586, -6.283185307179586, -6.283185307179586, -6.283185307179586]
  position_upper_rad: [6.283185307179586, 6.283185307179586, 6.283185307179586, 6.283185307179586, 6.283185307179586, 6.283185307179586]
  velocity_rad_s: [2.0943951023931953, 2.0943951023931953, 3.141592653589793, 3.141592653589793, 3.141592653589793, 3.141592653589793]  # 120, 120, 180 ... deg/s
  effort_Nm: [330.0, 330.0, 150.0, 54.0, 54.0, 54.0]
links:
  mass_kg: [7.369, 13.051, 3.989, 2.1, 1.98, 0.615]
  com_m:  # in DH frame i
  - [0.021, 0.0, 0.027]
  - [0.38, 0.0, 0.158]
  - [0.24, 0.0, 0.068]
  - [0.0, 0.007, 0.018]
  - [0.0, 0.007, 0.018]
  - [0.0, 0.0, -0.026]
