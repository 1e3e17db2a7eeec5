# Physical plausibility of one motion: the four ReinDiffuse metrics and the rapier scene check.

# Fraction of foot-contact frames whose foot slides faster than 0.5 m/s (foot skating).
float32 skate_ratio
# Mean height of the lowest foot joint above the ground when no foot touches it, metres.
float32 float_m
# Mean depth of joints below the ground, metres.
float32 penetrate_m
# Mean overlap of the two feet closer than 0.05 m, metres.
float32 clip_m
# True when the rapier ground scene check ran (false for a stand-in checker).
bool rapier_checked
# Frames in which a robot link penetrates the ground collider.
uint32 rapier_penetrating_frames
# Deepest ground penetration of any robot link, metres.
float32 rapier_max_penetration_m
# Frames in which two non-adjacent robot links collide.
uint32 rapier_self_collision_frames
# True when every metric is within the node's gate thresholds.
bool passed
# Physical reward (higher is better) used to pick the best candidate.
float32 reward
# Which checker produced this report.
string checker
