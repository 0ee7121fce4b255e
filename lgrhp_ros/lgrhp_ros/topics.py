"""Every topic of the graph and the QoS profiles they use: the one place their names live.

Nodes, tests, the analysis and the benchmarks import the names from here, so renaming a topic
is one edit. The table in the README ("The graph") lists the same topics with their types.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from lgrhp_core import LEFT, RIGHT

TERRAIN = "/lgrhp/terrain"                   # terrain -> oracle, planner, sim, controller (latched)
STEP_START = "/lgrhp/step_start"             # controller -> planner
CYCLE_START = "/lgrhp/cycle_start"           # planner -> oracle
LOCAL_OBJECTIVE = "/lgrhp/local_objective"   # oracle -> planner
PLAN = "/lgrhp/plan"                         # planner -> controller
CYCLE_REPORT = "/lgrhp/cycle_report"         # planner -> controller, recorder
JOINT_COMMAND = "/lgrhp/joint_command"       # controller -> sim (every control period)
TRACKING_ERROR = "/lgrhp/tracking_error"     # controller -> analysis
ROBOT_STATE = "/lgrhp/robot_state"           # sim -> controller (every control period)
CLOCK = "/clock"                             # sim -> every node (use_sim_time)
JOINT_STATES = "/lgrhp/joint_states"         # sim -> viewers (every 20 ms)
BASE_STATE = "/lgrhp/base_state"             # sim -> viewers (every 20 ms)
FOOT_WRENCHES = {LEFT: "/lgrhp/foot_wrenches/left", RIGHT: "/lgrhp/foot_wrenches/right"}
REAL_TIME_FACTOR = "/lgrhp/sim/real_time_factor"
MARKERS = "/lgrhp/markers"                     # scene -> Foxglove, the bag (visualization_msgs/MarkerArray)

#: depth of the per-cycle topics (plans, reports, starts, objectives): a few cycles of backlog
CYCLE_DEPTH = 10
#: the controller's tracking errors kept for a late subscriber: 20 s of simulated time at the
#: controller's 100 Hz. Under load the recorder discovered the controller after the robot had
#: fallen (2.4 s into a run) and the bag held none of the run's tracking samples.
TRACKING_DEPTH = 2000


def latched_qos() -> QoSProfile:
    """Reliable, transient local, depth 1: a late subscriber still gets the last message
    (the terrain)."""
    return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def history_qos(depth: int = CYCLE_DEPTH) -> QoSProfile:
    """Reliable, transient local, the last ``depth`` messages kept: the step starts. A subscriber
    that shows in the graph has not always been matched yet; the recorder, subscribed just before
    the first (standing) step start, still gets it (it takes a topic whose publishers are all
    transient local as transient local). Volatile subscribers (the planner) get new messages only."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def stream_qos(depth: int = 10) -> QoSProfile:
    """Reliable, volatile: the control-rate streams (robot state, joint commands), where a lost
    message would stall the synchronized simulator."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
