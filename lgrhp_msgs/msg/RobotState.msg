# The simulated robot's whole state every control period on /lgrhp/robot_state: the controller's
# input. One message instead of a sensor_msgs/JointState and a nav_msgs/Odometry halves the
# messages of the 500 Hz simulator <-> controller loop (Odometry's two covariance matrices alone
# cost more to decode than the rest). /lgrhp/joint_states and /lgrhp/base_state carry the same
# state at a lower rate for ROS tools.

# header.stamp: the simulated time; header.frame_id: the world frame.
std_msgs/Header header

string[] joint_names       # Pinocchio's joint order (URDF names); the joint arrays have this length
float64[] joint_position   # [rad]
float64[] joint_velocity   # [rad/s]
float64[] joint_effort     # [N m] the torque applied over the last control period (after clipping)
float64[] base_pose        # 7 values: base position [m] in the world, then its orientation as a quaternion x y z w
float64[] base_twist       # 6 values: base linear [m/s] then angular [rad/s] velocity, in the BASE frame (Pinocchio's free flyer)
