# Kinematic state of the arm, computed from joint_states by the ik_service node.
# Frames: flange_pose is pa10_flange in pa10_base_link (header.frame_id). Units: m, rad.

std_msgs/Header header
# Joint positions the state was computed from, in the order pa10_s1 ... pa10_w2 [rad].
float64[] positions
geometry_msgs/Pose flange_pose
# Arm angle psi (pa10_model.md section 3) [rad]; NaN when arm_angle_valid is false.
float64 arm_angle
bool arm_angle_valid
# Global configuration 0..7: bit k set when the k-th of q2, q4, q6 is negative.
int8 configuration
# Yoshikawa manipulability sqrt(det(J J^T)) of the 6x7 flange Jacobian.
float64 manipulability
# Condition number sigma_max / sigma_min of the flange Jacobian (inf when rank deficient).
float64 condition_number
float64 min_singular_value
# Which singular sets are near (thresholds are parameters of the publishing node).
bool near_elbow_singularity
bool near_wrist_singularity
bool near_shoulder_singularity
