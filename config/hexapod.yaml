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
  hip_limits_rad: [-1.4, 1.4]  # admits the largest path of the envelope, A = B = 0.06 m (1.241 rad); docs/config.md
  knee_limits_rad: [-2.8, 0.0]  # knee-forward branch: the knee angle is <= 0
  stand_height_m: 0.24          # hip above ground in the standing pose

ground:                      # Table 2.2, section 2.2
  kx_n_per_m: 2130.0
  bx_n_s_per_m: 1056.0
  ky_n_per_m: 3910.0
  by_n_s_per_m: 2745.0
  clamp_normal: true         # a ground only pushes
  mu: 0.0                    # Coulomb limit; 0 = unbounded, as in the thesis
  model: cvode               # cvode (stiff) | explicit (unstable at 1 ms) | ode_soft_contact (cross-check)
  cvode_rtol: 1.0e-3         # walking tripod within 0.003 % in speed of 1e-6 / 1e-9 m (docs/simulator.md)
  cvode_atol_m: 1.0e-6       # on foot positions (penetration ~3 mm); velocities use the same figure per millisecond
  link_collision: true       # the body, thighs and shanks collide with the ground too (the feet keep the force above); false: they pass through it

joint_control:               # section 4.1
  hip_kp_n_m_per_rad: 150.0
  hip_kd_n_m_s_per_rad: 2.5
  knee_kp_n_m_per_rad: 150.0
  knee_kd_n_m_s_per_rad: 2.5
  torque_limit_n_m: 20.0
  interpolation: hermite     # hermite | zero_velocity_cubic (Eq 4.1-4.2)
  pd_spring: trapezoidal     # explicit | trapezoidal | implicit: where in a physics step the simulator takes the PD spring (docs/simulator.md "Joint control")

simulator:
  physics_dt_s: 0.005         # 2 steps per control period: at 0.01 ripple and wave cannot meet issue 6 (docs/tuning.md); implicit joint damping + CVODE ground (docs/simulator.md)
  contact_event_step_s: 0.00125  # a step with a touchdown or lift-off is taken again in substeps this long or shorter (docs/simulator.md "Contact events")
  state_publish_every: 1     # control periods per HEXAPOD_STATE
  target_timeout_s: 0.025    # 2.5 control periods: then hold the last target (the bound is 3); one target late by a period is no hold
  hold_before_ramp_s: 0.2
  ramp_to_stand_s: 1.0
  gravity_m_per_s2: 9.81
  initial_drop_m: 0.0
  ode_stepper: step          # step (dWorldStep) | quickstep (dWorldQuickStep)

terrain:                     # the ground's shape (docs/terrain.md)
  kind: flat                 # flat | slope (a uniform slope, simulated in its own frame: states are relative to it) | steps | heightfield
  slope_pitch_deg: 0.0       # slope: the ground rises along +x (forward is uphill); 0 with flat
  slope_roll_deg: 0.0        # slope: the ground rises along +y (to the left); 0 with flat
  steps_pattern: blocks      # steps: blocks (up at even edges, down at odd) | stairs (up at every edge)
  steps_height_m: 0.03       # steps: each edge's rise (negative: down)
  steps_first_m: 0.3         # steps: the first edge's x (the robot starts at x = 0)
  steps_spacing_m: 0.6       # steps: between edges along x
  steps_count: 2             # steps: how many edges
  steps_edge_m: 0.005        # steps: a riser's width (the height's smooth rise; docs/terrain.md)
  heightfield_rms_m: 0.01    # heightfield: the heights' RMS
  heightfield_correlation_m: 0.1  # heightfield: Gaussian correlation length
  heightfield_seed: 1        # heightfield: the random field's seed
  heightfield_flat_until_m: 0.3   # heightfield: flat below this x, blending in over one correlation length
  heightfield_file: ""       # heightfield: a grid file instead of the random field (docs/terrain.md); "" for none

controller:
  rate_hz: 100.0             # section 4.1: 100 samples/s
  stats_period_s: 1.0
  state_timeout_s: 10.0      # lock-step, started by hand: stop when states stop for this long
  gait_command_min_interval_s: 0.1
  feedback:                  # sensory feedback into the CPG (docs/motion.md "Sensory feedback")
    law: open_loop           # open_loop (the thesis, Eq 4.10) | tegotae (Owaki 2013 load term) | phase_reset (at touchdown) | surface (swings land on the measured ground)
    tegotae_sigma_rad_per_s: 0.75  # tegotae: sigma at the mean stance load m g / (6 beta); 3.0 chatters more (docs/motion.md)
    phase_reset_gain: 0.15   # phase_reset: fraction of the phase's distance to touchdown removed at each touchdown
    surface_gain: 1.0        # surface: fraction of each touchdown's measured ground height taken into the leg's estimate (1: the last touchdown alone)
    surface_release_stance_fraction: 0.15  # surface: the offset eases off over this much of the stance after touchdown (docs/motion.md)
    surface_press_below_load_fraction: 0.3   # surface: a landed stance foot carrying less than this of m g / (6 beta) is pressed down
    surface_press_speed_damper_loads: 1.5    # surface: the press's speed, at which the ground's damper adds this many mean stance loads (0: no press)
  steering:                  # skid-steering by the left and right strides (docs/steering.md), when a turn rate or heading is commanded
    heading_gain_per_rad: 4.0   # stride differential per radian of heading error from the reference
    max_differential: 0.8       # d's bound: the right legs walk stride scale s + d, the left s - d (the outer one at most max(1, |s|))
    max_turn_rate_rad_s: 0.1    # a heading target's reference turns at most this fast

gait:                        # section 4.2, Table 4.1
  stride_a_m: 0.05
  swing_height_b_m: 0.05
  stance_depth_b2_m: 0.0
  stance_profile: constant_speed   # constant_speed | ellipse
  period_s: 1.0
  coupling_k: 2.0
  transition_s: 1.0          # one cycle: new lags within 2 cycles (docs/motion.md)
  duty_factor: {tripod: 0.5, ripple: 0.75, wave: 0.8333333333333334}
  foot_path:                 # constant_speed lift and landing (docs/motion.md "Walking constants"; docs/tuning.md)
    surface_offset_fraction: 0.6        # the lift is timed on a surface this fraction of m g / (6 beta Ky) above the stance line
    lift_ramp_cycle_fraction: 0.2       # rise I_u(3, b) to B
    lift_shape_b: 8                     # b of I_u(3, b): quick off the ground, gently to rest
    touchdown_ramp_cycle_fraction: 0.11 # descent from B to the surface (0.10-0.12 a plateau of the envelope, docs/tuning.md)
    landing_speed_m_per_s: 0.1          # through the surface at touchdown (at period_s)
    full_lift_swing_fraction: 0.25      # a shorter swing lifts B (1 - beta) / this (wave: 2/3 B)
    ramp_floor_period_s: 1.0            # a faster gait keeps the ramps' durations and lift speeds of this period (docs/motion.md)
    early_stance_dip_m: {tripod: 0.0, ripple: 0.0, wave: 0.0018}   # wave's hind feet stay down (works at 0.5-2.0 mm, docs/tuning.md)
    early_stance_dip_cycle_fraction: 0.2
    backward:                           # walking backwards, the mirrored path (docs/steering.md "Walking backwards")
      surface_offset_fraction: 0.24     # its landing hind feet carry far less than a forward step's fore feet
      lift_ramp_cycle_fraction: 0.3     # a gentler lift-off hands the load on to them more slowly
      stance_shift_m: 0.015             # towards the centre of mass ahead of the hips (a 1.2 rad hip limit allowed about 0.019)
  initial_gait: tripod

dmp:                         # Eq 3.3-3.6
  alpha_z: 25.0
  beta_z: 6.25

elanfis:                     # section 3.2
  rules: 30                  # not ELANFIS's only meta-parameter, as section 3.2 has it: the premise draw below has more (docs/motion.md)
  membership: von_mises      # von_mises (Eq 3.9) | bell
  center_jitter: 0.2         # fraction of the centre spacing
  width_min: 10.0
  width_max: 30.0
  bell_exponent_min: 1.0
  bell_exponent_max: 3.0
  ridge: 1.0e-9
  draws: 5
  seed: 42
