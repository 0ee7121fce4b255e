# The controller's step boundaries on /lgrhp/step_start: what the robot does from now on, and
# the measured state the planner plans the next cycle from (the receding-horizon trigger).
#
# Published when a step starts executing (EXECUTING: its plan starts now, and the next cycle is
# planned while it runs), when the robot stands and a cycle is to be planned from the standing
# state (STANDING: the start of a run, and the end of a fallback stand), and when a step boundary
# comes without a valid plan (FALLBACK: both feet stay down, the CoM is held over the support;
# a record, nothing to plan). Every plan's execution starts at the deadline its trigger gave.

uint8 EXECUTING=0
uint8 STANDING=1
uint8 FALLBACK=2

# stamp: the simulated time t of the measurement (the first control tick of the step boundary)
std_msgs/Header header

uint8 mode
int32 executed_cycle                 # EXECUTING: the cycle whose step starts now; FALLBACK: the cycle
                                     # that had no valid plan at its start; STANDING: -1
int32 plan_cycle                     # the cycle to plan from this state (-1: none)
uint8 swing_foot                     # CycleReport.LEFT/RIGHT: the foot that swings in plan_cycle's step
builtin_interfaces/Time deadline     # plan_cycle's deadline, which is also when its step starts:
                                     # the end of the executing step, or t + the standing budget
string reason                        # FALLBACK: why there was no valid plan

CentroidalState measured             # at stamp: CoM position and velocity and the centroidal angular
                                     # momentum, from Pinocchio on the measured q, v (world frame)
geometry_msgs/Pose left_sole_w       # [m] measured sole frames (left_sole_link, right_sole_link), world frame
geometry_msgs/Pose right_sole_w
uint32 left_surface_id               # Terrain.surfaces index each foot stands on
uint32 right_surface_id
