# UR5 kinematics: Universal Robots' published standard DH parameters (theta_i = q_i),
# and the joint limits of the UR5 (CB3) data sheet. Units: metres, radians, seconds, N m.
# The URDF models/ur5.urdf must reproduce these kinematics exactly (tests/test_cell.py).
dh:
  d_m: [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823]
  a_m: [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0]
  alpha_rad: [1.570796326794897, 0.0, 0.0, 1.570796326794897, -1.570796326794897, 0.0]
limits:
  position_lower_rad: [-6.283185307179586, -6.283185307179586, -6.283185307179586, -6.283185307179586, -6.283185307179586, -6.283185307179586]
  position_upper_rad: [6.283185307179586, 6.283185307179586, 6.283185307179586, 6.283185307179586, 6.283185307179586, 6.283185307179586]
  velocity_rad_s: [3.15, 3.15, 3.15, 3.15, 3.15, 3.15]  # 180 deg/s, as ur_description
  effort_Nm: [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
