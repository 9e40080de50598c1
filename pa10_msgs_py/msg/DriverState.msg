# State of the pa10_driver node: mode, power, safety latches and servo-loop statistics.

uint8 MODE_HOLD=0
uint8 MODE_POSITION=1
uint8 MODE_VELOCITY=2
uint8 MODE_EFFORT=3
uint8 MODE_TRAJECTORY=4

std_msgs/Header header
# Backend in use: "sim" or "arcnet".
string backend
uint8 mode
# Servo power on and brakes released.
bool enabled
bool brakes_engaged
# E-stop latched until the reset service is called.
bool estop_latched
# A backend fault (ARCNET timeout, alarm) is active; fault_message says which.
bool fault
string fault_message
# Per-axis alarm codes (ARCNET servo alarm code, 0 = none), order pa10_s1 ... pa10_w2.
uint16[] alarm_codes
# Communication-CPU alarm code (0 = none).
uint16 comm_alarm_code
# Per-axis flags: 1 when the joint is at (within margin of) a position limit.
bool[] at_limit
# True while a stale command stream holds the arm (no command within command_timeout).
bool command_timed_out
bool trajectory_active

# Servo-loop statistics since start.
uint64 cycles
uint64 missed_cycles
uint32 max_consecutive_missed
float64 period_target
float64 period_mean
float64 period_p99
float64 period_max
float64 compute_mean

# Command statistics since start.
uint64 commands_accepted
uint64 commands_rejected
uint64 commands_wrong_mode
uint64 commands_clamped
uint64 command_timeouts
string last_rejection
