# A text motion goal for motion_node (topic /motion_goal_ex).
# A plain std_msgs/String on /motion_goal is the same goal with every other field at its default.

# Caller's id, echoed in the MotionResult; empty: the node assigns "goal-<n>".
string goal_id
# What the motion should be, e.g. "a person walks forward" (1..1000 characters, no control characters).
string text
# Length of the motion in seconds, in (0, 9.8].
float32 duration_s
# Sampler seed; negative: the node picks one.
int64 seed
# How many candidates may be generated before the best is sent; 0: the node's num_candidates.
uint32 num_candidates
# Classifier-free guidance scale; 0: the node's `guidance` parameter (whose own 0 means the
# model's guidance_param). Negative or NaN is rejected.
float32 guidance
