# The controller's tracking of the current centroidal plan on /lgrhp/tracking_error
# (every tracking_error_period_s of simulated time). World frame throughout.

std_msgs/Header header                # stamp: the simulated time

int32 cycle                           # the plan's cycle; -1 while standing without a plan
uint8 swing_foot                      # CycleReport.LEFT/RIGHT: the plan's swinging foot
bool left_in_contact                  # the controller's contact schedule at this time
bool right_in_contact
geometry_msgs/Point com_pos_w         # [m] measured CoM
geometry_msgs/Point com_ref_w         # [m] planned CoM (the reference tracked now)
geometry_msgs/Vector3 com_pos_err_w   # [m] measured - planned CoM position
geometry_msgs/Vector3 ang_mom_err_w   # [kg m^2/s] measured - planned angular momentum about the CoM
geometry_msgs/Point left_foot_pos_w   # [m] measured left sole position
geometry_msgs/Point right_foot_pos_w  # [m] measured right sole position
geometry_msgs/Vector3 left_foot_err_w   # [m] measured - desired left sole position
geometry_msgs/Vector3 right_foot_err_w  # [m] measured - desired right sole position
float64 qp_time_s                     # [s] wall time of this tick's controller computation
string qp_status                      # the QP solver's status (e.g. PROXQP_SOLVED)
