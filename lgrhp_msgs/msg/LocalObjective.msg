# The oracle's answer for one cycle on /lgrhp/local_objective: the local objective
# (x*, p*, T*) the short-horizon TO is pulled toward.

# header.stamp: the simulated time it was published; header.frame_id = "world"
std_msgs/Header header

string terrain_name                 # the CycleStart.terrain_name this answers (Terrain.name)
uint32 cycle                        # the CycleStart.cycle this answers
uint8 swing_foot                    # CycleReport.LEFT or CycleReport.RIGHT

CentroidalState target_state        # x*, world frame

# p*: the swing foot's landing point on target_surface_id, world frame [m], and the same
# point as p* = v0 + a1 r1 + a2 r2 along the surface's borders (r1 = v1 - v0,
# r2 = v3 - v0), a1, a2 in [0, 1].
geometry_msgs/Point contact_pos_w
uint32 target_surface_id
float64 a1
float64 a2

float64[3] phase_durations_s        # [s] T*: pre-swing, swing, landing
float64 inference_time_s            # [s] wall-clock time of the oracle's prediction
builtin_interfaces/Time deadline    # the cycle's deadline (CycleStart.deadline), when its step starts
