# Sent by the planner at the start of each RHP cycle on /lgrhp/cycle_start: the state the
# cycle plans from, asking the oracle for the local objective of that cycle.

# header.stamp: the simulated time of the measurement the cycle plans from (its StepStart);
# header.frame_id = "world".
std_msgs/Header header

string terrain_name                # the terrain the cycle plans on (Terrain.name): a node answers only on it
uint32 cycle                       # cycle index within the episode, from 0
uint8 swing_foot                   # CycleReport.LEFT or CycleReport.RIGHT: the foot that swings

CentroidalState state              # x0, world frame

geometry_msgs/Point left_foot_pos_w    # [m] p0 of the left foot (sole centre), world frame
geometry_msgs/Point right_foot_pos_w   # [m] p0 of the right foot (sole centre), world frame
uint32 left_surface_id             # Terrain.surfaces index the left foot stands on
uint32 right_surface_id            # Terrain.surfaces index the right foot stands on

# Terrain.surfaces indices of the next surfaces in the contact sequence; entry 0 is the
# surface the swing foot lands on in this cycle.
uint32[] next_surface_ids

float64 time_budget_s              # [s] deadline - header.stamp (the duration of the motion under execution)
builtin_interfaces/Time deadline   # simulated time by which the plan must be ready; its step starts then
float64 deviation_scale            # share of the measured CoM deviation carried into state (1: all of it;
                                   # less: limited by the kinematic polytopes; 1 offline)
geometry_msgs/Point goal_com_pos_w # [m] the episode's CoM goal, world frame
