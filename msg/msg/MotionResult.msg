# The answer to one goal (topic /motion_result): exactly one per goal the node received.

# The best candidate passed the physics gate; trajectory also published on /motion_trajectory.
uint8 STATUS_OK=0
# The goal was invalid (see status_message); nothing generated.
uint8 STATUS_REJECTED=1
# The goal queue was full; resend later.
uint8 STATUS_BUSY=2
# Generation, retargeting or checking failed (see status_message), or the node shut down first.
uint8 STATUS_FAILED=3
# No candidate passed the physics gate; the best one by reward is attached.
uint8 STATUS_GATE_FAILED=4
# Canceled through the action /generate_motion before or while it was generated; nothing published.
uint8 STATUS_CANCELED=5

std_msgs/Header header
string goal_id
string text
uint8 status
string status_message
# Which generator made the motion, e.g. "stand-in generator, no model loaded".
string generator
# Candidates generated for this goal.
uint32 candidates_tried
# Joint trajectory for the robot URDF (empty unless status is OK or GATE_FAILED).
trajectory_msgs/JointTrajectory trajectory
# Pose of the robot root in header.frame_id, one per trajectory point.
geometry_msgs/Pose[] root_poses
PhysicsReport physics
Timings timings
# Prompt coverage (eval::coverage), when the checkpoint ships a caption index (captions.json/.npy).
# false: unknown (no index, e.g. the stand-in generator), and covered is false.
bool coverage_known
# The prompt is near a training caption (cosine >= 0.70) and, once sampled, the chosen motion shows
# the family those captions name (the kinematic classifier).
bool covered
# Cosine of the nearest training caption in the model's text encoder space (0 when unknown).
float32 coverage_nearest_cosine
# Why the prompt is not covered (empty when covered or unknown).
string coverage_reason
