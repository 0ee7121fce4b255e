# A centroidal plan of one RHP cycle on /lgrhp/plan, complete enough to be checked on
# its own (dynamics, friction, surfaces, timing). World frame throughout.
#
# Knots: knot 0 is the initial state; each phase q has knots_per_phase intervals of length
# phase_durations_s[q] / knots_per_phase (forward Euler). With S planned steps there are
# 3 S phases and num_knots = 3 S knots_per_phase + 1.

# header.stamp: ready_time
std_msgs/Header header

uint32 cycle
string method                       # "lgrhp" or "baseline"
uint8 swing_foot                    # CycleReport.LEFT/RIGHT: the foot that swings in step 0
float64 mass_kg                     # [kg] the robot mass the plan was computed with

# Simulated times. knot_times_s count from start_time. A plan is executed only if ready_time <=
# start_time (zero times: an offline plan, not placed on the robot's timeline).
builtin_interfaces/Time start_time  # when its executed step starts: the cycle's deadline
builtin_interfaces/Time ready_time  # when it became usable: synchronized mode, the cycle's start + its
                                    # compute time (charged as simulated time); realtime, when published

uint32 num_steps                    # S: executed step + prediction horizon
uint32 num_executed_steps           # steps of this plan that are executed (1)
uint32 knots_per_phase              # N_k
float64[] phase_durations_s         # [s] 3 S values: pre-swing, swing, landing of each step

float64[] knot_times_s              # [s] num_knots values, from 0 (= start_time)
geometry_msgs/Point[] com_pos_w     # [m] num_knots
geometry_msgs/Vector3[] com_vel_w   # [m/s] num_knots
geometry_msgs/Vector3[] ang_mom_w   # [kg m^2/s] num_knots, about the CoM

# Contact points: 4 foot corners of the left foot, then 4 of the right foot.
# Row-major arrays of shape (num_knots, 8, 3): the position [m] and force [N] of each
# corner at each knot. The force at knot k acts over the interval k -> k+1 (piecewise
# constant); the last knot repeats the last interval's force. A swinging foot's force is 0.
uint32 num_contact_points           # 8
float64[] contact_pos_w
float64[] contact_force_w
# Shape (num_knots, 2) [left, right]: the Terrain.surfaces index each foot stands on over
# the interval starting at each knot, -1 while it swings.
int32[] contact_surface_ids

# Foot placements: the initial left and right foot, then the landing of each step.
geometry_msgs/Point[] foot_pos_w    # [m] sole centre, 2 + S entries
uint8[] foot_ids                    # CycleReport.LEFT/RIGHT, 2 + S entries
uint32[] foot_surface_ids           # Terrain.surfaces index, 2 + S entries

float64 cost                        # the TO's objective value
