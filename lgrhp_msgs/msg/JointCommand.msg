# Joint-level command from the controller to the simulator on /lgrhp/joint_command.
# The simulator applies, every simulation step until the next command:
#   tau = effort_ff + kp (position - q) + kd (velocity - q_dot), clipped to the effort limits.

# header.stamp: the simulated time this command is for.
std_msgs/Header header

string[] name            # joint names (URDF names); all arrays have this length
float64[] effort_ff      # [N m] feed-forward torque
float64[] position       # [rad] PD position target
float64[] velocity       # [rad/s] PD velocity target
float64[] kp             # [N m/rad]
float64[] kd             # [N m s/rad]
