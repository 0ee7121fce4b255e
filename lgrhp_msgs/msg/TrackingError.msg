# The controller's tracking error against the current centroidal plan on /lgrhp/tracking_error.

std_msgs/Header header

uint32 cycle                          # the plan's cycle
geometry_msgs/Vector3 com_pos_err_w   # [m] measured - planned CoM position, world frame
geometry_msgs/Vector3 ang_mom_err_w   # [kg m^2/s] measured - planned angular momentum
geometry_msgs/Vector3 left_foot_err_w   # [m] measured - desired left sole position
geometry_msgs/Vector3 right_foot_err_w  # [m] measured - desired right sole position
