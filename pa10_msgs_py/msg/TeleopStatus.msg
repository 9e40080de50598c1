# Status of the teleop bridge (pa10_teleop omni_bridge), published at its status rate and on every change.

uint8 DISABLED=0
uint8 ALIGNING=1
uint8 ENGAGED=2
uint8 CLUTCHED=3
uint8 FAULT=4

std_msgs/Header header
uint8 state
# Why the last transition happened (or why an engage was refused).
string reason
# The PA10 command path can take commands (an engage would be accepted); why not otherwise.
bool robot_ready
string robot_why
# When the last transition happened.
builtin_interfaces/Time transition_stamp
# input profile (crtk, saw, omni_msgs, geomagic_control), mode (position, rate, hybrid),
# output (servo_pose, ik_position).
string input_profile
string mode
string output
# Stamp of the last accepted device sample; age of it when this status was made [s].
builtin_interfaces/Time last_sample_stamp
float64 sample_age
# The device position the bridge reads (filtered, omni_base, m): every input profile gives the same.
geometry_msgs/Point device_position
# Debounced button states (button1 = grey/front, button2 = white/back) and stuck flags.
bool button1
bool button2
bool button_stuck
# The force last sent to the device (omni_base, N) and the robot's tracking error (commanded minus
# measured flange position, pa10_base_link, m).
geometry_msgs/Vector3 force
float64 tracking_error
# Counters since start.
uint64 samples_accepted
uint64 samples_rejected
uint64 stale_samples
uint64 non_finite_samples
uint64 unit_errors
uint64 glitches
uint64 frame_errors
uint64 capped_steps
string last_rejection
