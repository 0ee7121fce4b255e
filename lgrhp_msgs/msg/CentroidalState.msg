# Centroidal state x = [c, c_dot, L] (9 values), world frame.

geometry_msgs/Point com_pos_w       # [m] CoM position c
geometry_msgs/Vector3 com_vel_w     # [m/s] CoM velocity c_dot
geometry_msgs/Vector3 ang_mom_w     # [kg m^2/s] angular momentum L about the CoM
