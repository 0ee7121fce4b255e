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
  # margins that plans and the controller keep (lgrhp_core.margins): each loaded foot's centre of
  # pressure at least cop_margin_m [m] inside its sole's edges (the force points are the sole's corners
  # inset by it; below half the sole's width, 0.065 m), and each corner force's tangent components within
  # friction_use_max (0, 1] of the pyramid. The data sets, oracles and tables were made with 0.0 and 1.0.
  cop_margin_m: 0.0
  friction_use_max: 1.0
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
    # the paper's CS2: one large slope tilted about the lateral axis, its front edge lowered
    # (downhill forward, the authors' Y_positive patches); evaluated on the cycles around it
    # (3 before its landing, it, 2 after)
    CS2: {num_steps: 12, slope_deg: [5.0, 12.0], large_slope_deg: [17.0, 25.0], large_slope_step: [4, 7],
          large_slope_downhill: forward, window_cycles: 6, window_cycles_before: 3}
    # beyond the paper: the large slope tilted about any horizontal axis (a quarter of them run
    # outward, away from the other foot); the same seed gives the same terrain as CS2 but for
    # the large slope's axis
    CS2-any: {num_steps: 12, slope_deg: [5.0, 12.0], large_slope_deg: [17.0, 25.0], large_slope_step: [4, 7],
              window_cycles: 6, window_cycles_before: 3}

planner:
  knots_per_phase: 8
  # [s] phase duration bounds: pre-swing and landing (double support), swing (single support)
  double_support_s: [0.05, 0.5]
  swing_s: [0.7, 1.2]
  nominal_phase_durations_s: [0.25, 0.8, 0.25]
  angular_momentum_bound: 5.0          # |L| and |L_dot| components
  # CoM kinematic polytopes (lgrhp_planner.kinematics): 'inner' (every data set, oracle and table
  # was made with it) or 'grown' (each face as far out as Talos's reachable CoM hull allows)
  com_polytope: inner
  com_polytope_slack_m: 0.0            # > 0 loosens the CoM kinematic polytopes (the analysis of what binds)
  # a running cost weight x sum tau (c_z - z_feet - nominal_m)^2 [m]: the CoM near nominal_m above the
  # footholds in contact (reference: their mean, or the lowest; single_support_only: swing phases only;
  # below_only: only a CoM below nominal_m costs, a floor).
  # Off (weight 0): every data set, oracle and table was made without it. The plans crouch to
  # 0.51-0.75 m (0.88 m standing); with weight 3000 the held-out CS2 falls moved, their number did not,
  # and the baseline fell more (benchmarks/physics/README.md)
  com_height: {nominal_m: 0.8, weight: 0.0, single_support_only: false, reference: mean, below_only: false}
  # swing foot (sole centre) relative to a LEFT stance foot, in the stance surface frame [m];
  # mirrored in y for a right stance foot
  step_reach_m: {x: [-0.5, 0.7], y: [-0.45, -0.13], z: [-0.3, 0.3]}
  foot_edge_margin_m: 0.03             # how far the foot corners stay inside patch edges: clear of a
                                       # neighbouring patch's wall (closed loop; the data set was made with 0)
  # more of it at an edge whose neighbour rises (Terrain.edge_rises_m): min(max_m, per_rise x the rise),
  # because the shin's collision hull (it reaches 15 cm outside the leg's axis near the ankle) leans over
  # the higher patch's wall as the CoM passes the stance foot (the baseline's CS1 falls 24, 29 and 64
  # began with the stance shin on the patch ahead, the toe 3 cm from a 10 cm rise). 0: off. Tried, 0.5 and
  # 0.06 m: the baseline's CS1 shin falls went, as many others came (12/20 walked either way), and LG-RHP's
  # CS2 20 x 2 fell 11 times against 2 (benchmarks/physics/README.md)
  edge_rise_margin: {per_rise: 0.0, max_m: 0.0}
  local_objective_weight: 1.0e4
  goal_weight: 1.0
  # LG-RHP with the next-step check (lgrhp_planner.lookahead, ./lgrhp evaluate --methods
  # lgrhp-checked): its extra candidates and checks stop at this share of the cycle's budget, and
  # after max_iter iterations (converged LG-RHP cycles of the CS2-any evaluation: <= 59); depth:
  # how many next cycles a check plans (CS2-any validation windows under Talos's bounds, one
  # worker: depth 1 walks 51 of 72, depth 2 49); when the oracle's objective does not pass, the
  # baseline with fallback_prediction_steps (0: none) is solved next, for at most
  # fallback_budget_fraction of the budget (same windows: see docs/components.md)
  lookahead: {budget_fraction: 0.9, max_iter: 60, depth: 1, fallback_prediction_steps: 1, fallback_budget_fraction: 0.6}
  lgrhp_eps: {CS1: 0.6, CS2: 0.15, CS2-any: 0.15, flat: 0.6, custom: 0.6}
  # ipopt, or fatrop (the same NLP in stage order, solved by a structure-exploiting interior
  # point; ./lgrhp bench planner's solver table: it needs more iterations on these TOs and does
  # not stop at a cycle's deadline, see docs/components.md)
  solver: ipopt
  fatrop:
    tol: 1.0e-6
    max_iter: 3000
    lgrhp_max_iter: 200
  ipopt:
    linear_solver: mumps
    mumps_pivot_order: 0               # AMD: about 1.7x faster than the default ordering on these KKT systems
    tol: 1.0e-6
    # none: Ipopt's default gradient-based scaling, fixed from the first iterate's gradients, cost
    # the baseline more iterations (./lgrhp bench planner against benchmarks/gradient_scaling/,
    # same day: 1-step PH median 42 -> 37 on CS1, 43 -> 38 on CS2-any; 2-step 50 -> 48, 54 -> 50;
    # LG-RHP 17-20 either way); the data sets and evaluation tables before 2026-12-17 were made
    # with gradient-based
    nlp_scaling_method: none
    # Ipopt's fast_step_computation (no residual computed to check each linear solve) on TOs of
    # at most this many steps: LG-RHP and the 1-step PH take the same iterations 12-14% faster
    # (the 2-step PH 1% fewer iterations); the 3-step PH, the ground truth, needed 23% more
    # iterations with it and found another local optimum once, so it keeps the check
    fast_step_max_steps: 2
    max_iter: 3000                     # the baseline's TOs (converged held-out cycles: <= 227 iterations)
    # LG-RHP's one-step TO: its converged held-out cycles took <= 62 iterations (640 cycles); a
    # cycle still unconverged at 200 is FAILED then instead of after the 250-1150 iterations
    # (3-8 s) Ipopt needs to prove it infeasible
    lgrhp_max_iter: 200
    wall_time_cap_s: 30.0              # a hard stop (> 10x any budget): a cycle not converged by then is FAILED
    # a warm-started cycle (the solution of two cycles before) also reuses its multipliers, with
    # Ipopt's warm_start_init_point: LG-RHP's median solve 7.0% -> 4.0% of the budget on CS1
    # (./lgrhp bench planner, benchmarks/planner_bench.md against benchmarks/dual_warm_start/);
    # the offline evaluation's tables were made before, with the primal warm start only
    dual_warm_start: true
    warm_start_push: 1.0e-6            # how far inside the bounds the warm start is pushed
    warm_start_mu_init: 1.0e-4         # the barrier parameter a warm start begins with; Ipopt reads it only
                                       # under the monotone barrier (mu_strategy: adaptive here ignores it)

sim:
  # MuJoCo Talos (sim_node/lgrhp_sim). 1 ms steps; implicitfast integrates joint damping and the
  # PD's kd implicitly (stable on the light wrist/gripper links with stiff gains), Newton with
  # an elliptic friction cone converges in a few iterations on the foot contacts.
  timestep_s: 0.001
  integrator: implicitfast
  solver: newton
  cone: elliptic
  iterations: 50
  ls_iterations: 20
  tolerance: 1.0e-8
  # frictional over normal impedance: 10 makes stuck feet creep 10x less (a loaded foot on a 23 deg
  # slope creeps 0.08 mm/s instead of 0.8 mm/s)
  impratio: 10.0
  # Higher than contact.friction_coefficient (0.3) on purpose: the planner bounds each tangent
  # component by mu f_n (a 4-facet pyramid), whose diagonals reach sqrt(2) mu = 0.42 > 0.3, while
  # MuJoCo's elliptic cone is round; 0.5 contains the planner's pyramid with a small margin.
  friction_coefficient: 0.5
  terrain_thickness_m: 0.1            # each surface is a solid reaching this far below its polygon
  fall_base_drop_m: 0.4               # fallen: base this much closer to the higher sole than at the start, or
  fall_tilt_deg: 45.0                 #   the base's z axis this far from vertical

controller:
  control_period_s: 0.002              # one QP every 2 ms of simulated time (500 Hz)
  # the robot fell: its CoM this far from the reference it tracks (the controller stops the run;
  # the bag summary's "robot fell" uses the same number on the recorded tracking errors)
  fall_com_error_m: 0.2
  # the receding-horizon loop (lgrhp_controller.tracking): cycle 0 and every re-plan after a
  # fallback are planned while the robot stands for standing_budget_s (the nominal step); a
  # fallback stands fallback_stand_s before the cycle is planned again; max_attempts fallbacks in
  # a row on one cycle fail the episode; a synchronized wait for the planner's verdict ends after
  # verdict_timeout_s of wall time (a planner that died)
  loop: {standing_budget_s: 1.3, fallback_stand_s: 1.0, max_attempts: 3, verdict_timeout_s: 10.0}
  # the command computed from the state at t is applied from t + 1 period (2 ms of actuation
  # latency, as on the robot): the synchronized simulator steps while the controller computes
  command_latency_periods: 1
  # task weights of the inverse-dynamics QP (dimensionless, relative)
  # base_orientation 0.05 (was 0.5) and com_kp 25 (was 40), with swing_clearance_m 0.09 (was 0.06): on
  # 20 held-out CS2 windows through physics (./lgrhp physics, LG-RHP) 17 walked against 10 (CHANGELOG.md)
  weights: {momentum_linear: 100.0, momentum_angular: 0.005, swing_foot: 1.0, base_orientation: 0.05,
            posture_legs: 1.0e-3, posture_upper_body: 0.1, force_reference: 1.0e-5, acceleration_regularisation: 1.0e-6}
  gains:                               # PD gains [1/s^2]; damping is 2 sqrt(kp)
    com_kp: 25.0
    angular_momentum_kp: 5.0           # [1/s] on L
    swing_foot_kp: 100.0
    base_orientation_kp: 100.0
    posture_kp: 20.0
    contact_kp: 10.0                   # drift correction of the stance feet
  joint_pd: {kp: 0.0, kd: 2.0}         # sent with the torques, applied by the simulator every step
  # joints left out of the QP (locked at the posture in its model, 38 -> 20 DoF) and held by the
  # simulator's PD with the full model's gravity torque as feed-forward: kp = 20 x effort limit
  # [N m/rad] (the limit is reached 0.05 rad off the posture), kd = 0.05 s x kp
  locked_joints: {prefixes: [arm_, gripper_, head_], kp_per_effort_limit: 20.0, kd_per_kp_s: 0.05}
  # each QP joint's acceleration keeps it margin_rad inside its URDF range over horizon_s (q + v T +
  # dv T^2 / 2): MuJoCo enforces the range, and an ankle the QP drove into its dorsiflexion limit made
  # the simulator's contact forces differ from the QP's and the trailing foot roll (CS2 seed 14)
  joint_limits: {enabled: true, margin_rad: 0.02, horizon_s: 0.05}
  # the centre-of-pressure and friction margins the QP keeps: plan (contact.cop_margin_m and
  # contact.friction_use_max, the plans' own) or sole (the whole sole and pyramid)
  contact_margins: plan
  # the mu of the QP's friction pyramids: plan (the plans' own, contact.friction_coefficient x
  # friction_use_max) or world (the largest 4-facet pyramid inside the simulator's elliptic cone,
  # sim.friction_coefficient / sqrt(2), x friction_use_max: the controller uses what the ground has).
  # world: 105 of 120 CS2 windows walked in physics against 94, 22 falls against 31 (the plans' 0.3
  # along the large slope is what standing on it takes; benchmarks/physics/README.md)
  friction_pyramid: world
  force_ramp_s: 0.05                   # contact force bound ramps to/from zero when a foot lifts off / lands
  # where the ramp starts (ends): bound, the QP's 2 x weight (the bound bites only in the last ~10 ms: a
  # lifting foot's 400 N moves to the other foot in 8 ms), or load, the plan's normal load on the foot (it
  # leaves over the whole ramp). load, tried: CS2 20 x 2 in physics 35/40 windows and 6 falls against 38
  # and 2, the baseline's CS1 8/20 against 12 (benchmarks/physics/README.md)
  force_ramp_from: bound
  min_normal_force_n: 0.0
  # the QP's matrices: compiled (C, built once into ~/.cache/lgrhp by ./lgrhp setup) or interpreted
  # (CasADi's SX virtual machine, ~10x slower; also what runs when no C compiler is found)
  qp_function: compiled
  # the tick from the state to the torques: native (C++, lgrhp_controller/native/tick.cpp, built once
  # by ./lgrhp setup; needs the compiled QP functions) or python (the same steps in Python, slower)
  tick: native
  # ProxSuite's iteration caps per solve (warm-started ticks take 1-10 iterations; uncapped, a
  # fallen robot's QP once kept the solver going for minutes): a capped solve counts as unsolved
  qp_max_iterations: 1000
  qp_max_inner_iterations: 100
  swing_clearance_m: 0.09              # apex of the swing above the highest ground under its path (6 cm: the foot scraped)
  landing_depth_m: 0.01                # the swing aims this far into the landing surface (sure touch-down)
  # a landing foot still more than gap_m above its landing pose at the planned touch-down keeps coming
  # down at descent_speed_mps, unloaded, for at most max_wait_s, and is loaded when it meets the surface
  # (lgrhp_controller.reference.TouchDown; 0: loaded at the planned time wherever it is)
  touch_down: {max_wait_s: 0.0, gap_m: 0.005, descent_speed_mps: 0.1}

# Each node's ROS parameters and their defaults: a node declares exactly these (override with
# `--ros-args -p name:=value`). Times in seconds; "" = unset. The controller also takes the
# timing of controller.loop and controller.command_latency_periods as parameters, the simulator
# the control period of controller.control_period_s.
nodes:
  terrain:
    terrain_file: ""
    family: CS1
    seed: 0
    num_steps: 0                       # 0: the family's
    episodes: 1                        # > 1: a new terrain (seed + i) after each episode's last report
    episode_cycles: 0                  # cycles per episode (0: the terrain's episode steps)
    advance_on: report                 # report: the episode's last cycle report (no robot); walked: the
                                       # controller's "episode done" step start
  planner:
    method: lgrhp                      # lgrhp | baseline
    prediction_steps: 1                # the baseline's PH length
    loop: closed                       # closed: plan each step start; open: chain plans (no robot)
    sim_mode: synchronized             # synchronized: compute time is charged as simulated time; realtime
    synchronized_clock: thread_cpu     # synchronized: the planner's own work charged as the CPU time of its
                                       # thread (a core of its own), or wall (the wall clock, load included)
    online: true                       # enforce each cycle's budget
    max_cycles: 0                      # open loop: 0 = the terrain's episode steps
    eps: -1.0                          # LG-RHP's objective tolerance; < 0: planner.lgrhp_eps of the family
    oracle_timeout_s: 10.0             # open loop: give up waiting for an objective
    exit_when_done: false              # open loop: exit after the episode
    wait_for_subscribers_s: 0.0        # wait this long for the recorder (and the oracle) before planning
  oracle: {checkpoint: "", checkpoint_dir: ""}   # "" = the committed oracle of the terrain's family
  controller:
    mode: synchronized                 # synchronized | realtime
    expected_cycles: 0                 # steps to walk (0: hold the start posture)
    episodes: 1                        # > 1: walk a new terrain after each episode (see the node)
    final_stand_s: 1.0                 # stand this long after the last step
    tracking_error_period_s: 0.01
    wait_for_planner_s: 120.0          # give up when no planner listens by then
    realtime_priority: 50              # SCHED_FIFO priority of the 500 Hz loop when permitted (0: normal)
  sim:
    mode: synchronized                 # synchronized: one control period per command; realtime
    duration_s: 0.0                    # 0: run until stopped
    terrain_file: ""                   # "": wait for /lgrhp/terrain
    rtf_log_period_s: 5.0
    auxiliary_period_s: 0.02           # joint states, base state, wrenches, clock for viewers
    republish_period_s: 0.5            # synchronized: resend the last state when no command came
    wait_for_recorder_s: 0.0
    push_force_n: [0.0, 0.0, 0.0]      # a push on the base [N, world frame] ...
    push_start_s: -1.0                 # ... from this simulated time (< 0: none) ...
    push_duration_s: 0.1               # ... for this long
  scene:
    rate_hz: 10.0                      # scene updates per simulated second (markers, live view)
    view_port: 0                       # > 0: serve the scene to Foxglove on ws://127.0.0.1:<port> (run --view)
  recorder: {output_dir: bags, bag_name: "", discovery_period_s: 0.5, flush_period_s: 1.0, chunk_size_bytes: 262144,
             realtime_priority: 40}    # below the controller's: beside a real-time controller it still takes every message
  bag_player: {bag: "", rate: 1.0, topics: [""], start_delay_s: 1.0}
