# The default pih_drake cell (../shared/DESIGN.md). Units: metres, degrees, SI.
# Frames: W world (z up), B UR5 base (DH frame 0), F flange (DH frame 6), T tool centre
# point, P pipe end face (+z out of the end face), H hole entry (+z out of the bore, +x up).
pipe:
  radius_m: 0.006
  length_m: 0.120
fitting:
  bore_radius_m: 0.0064
  bore_depth_m: 0.020
  chamfer_m: 0.0
poses:
  X_WB: {translation: [0.0, 0.0, 0.0], rpy_deg: [0.0, 0.0, 0.0]}
  # Bore axis horizontal, pointing back at the robot (z_H = -x_W), x_H = world up.
  X_WH: {translation: [0.55, 0.0, 0.20], rpy_deg: [0.0, -90.0, 0.0]}
  X_FT: {translation: [0.0, 0.0, 0.15], rpy_deg: [0.0, 0.0, 0.0]}
  X_TP: {translation: [0.0, 0.0, 0.07], rpy_deg: [0.0, 0.0, 0.0]}
