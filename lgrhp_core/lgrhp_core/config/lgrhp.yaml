# The one project configuration shared by TO, controller and simulator.
# Geometry and mass are NOT typed here: they are read from the Talos model (lgrhp_core.talos).

robot:
  urdf: talos_reduced_box.urdf        # example-robot-data, talos_data/robots/
  srdf: talos.srdf                    # example-robot-data, talos_data/srdf/
  reference_posture: half_sitting     # SRDF group state
  sole_frames: {left: left_sole_link, right: right_sole_link}
  foot_links: {left: leg_left_6_link, right: leg_right_6_link}

contact:
  friction_coefficient: 0.3           # mu, linearised as a 4-facet pyramid
  force_component_limit_n: 400.0      # |f_x|, |f_y|, |f_z| bound per corner
  gravity_mps2: [0.0, 0.0, -9.81]

terrain:
  format_version: 1
  patch_length_m: 0.575               # along x (walking direction)
  patch_width_m: 1.0                  # along y (each column is one patch wide)
  goal_distance_m: 30.0               # CoM goal this far ahead of the start
  families:
    flat: {num_steps: 10, slope_deg: [0.0, 0.0]}
    CS1: {num_steps: 28, slope_deg: [5.0, 12.0]}
    CS2: {num_steps: 12, slope_deg: [5.0, 12.0], large_slope_deg: [17.0, 25.0], large_slope_step: [4, 7]}
