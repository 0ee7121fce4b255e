# One RHP cycle's outcome on /lgrhp/cycle_report: its budget, timing and status.

uint8 ONLINE=0    # converged within the time budget
uint8 TIMEOUT=1   # not converged by the deadline (stopped there), or converged after it
uint8 FAILED=2    # no solution (infeasible, solver error, bad input)

uint8 LEFT=0      # foot identifiers, used by every lgrhp_msgs message
uint8 RIGHT=1

std_msgs/Header header

uint32 cycle
string method                 # "lgrhp" or "baseline"
uint32 horizon_steps          # steps planned (1 for LG-RHP, 1 + PH length for the baseline)
uint8 swing_foot
uint8 status                  # ONLINE, TIMEOUT or FAILED

float64 time_budget_s         # [s] duration of the motion under execution
float64 oracle_time_s         # [s] waiting for and computing the local objective
float64 solve_time_s          # [s] wall-clock TO solve time
float64 total_time_s          # [s] oracle + solve (compared with the budget)

# Simulated times (zero for offline cycles, which are not placed on the robot's timeline)
builtin_interfaces/Time cycle_start_time  # the measurement the cycle planned from (StepStart.header.stamp)
builtin_interfaces/Time deadline          # when its step was to start
builtin_interfaces/Time ready_time        # when its plan became usable (zero: no plan)

string solver                 # e.g. "ipopt"
string solver_status          # the solver's own return status
int32 iterations
float64 cost
string message                # why it failed, empty otherwise
