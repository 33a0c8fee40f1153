# Hexapod robot, gains and rates: the one file both processes read.
# Every field is required; units are in the names. docs/config.md explains each.
format_version: 1

robot:                       # Table 2.1
  body:  {length_m: 0.5,  width_m: 0.3,  thickness_m: 0.05,  mass_kg: 2.0}
  thigh: {length_m: 0.15, width_m: 0.01, thickness_m: 0.001, mass_kg: 0.5}
  shank: {length_m: 0.15, width_m: 0.01, thickness_m: 0.001, mass_kg: 0.5}
  hip_x_m: [0.25, 0.0, -0.25]   # front, middle, back, in the body frame
  hip_y_m: 0.15                 # left legs at +y, right legs at -y
  hip_z_m: 0.0
  hip_limits_rad: [-1.2, 1.2]
  knee_limits_rad: [-2.8, 0.0]  # knee-forward branch: the knee angle is <= 0
  