# Physical plausibility of one motion: the four ReinDiffuse metrics and the rapier scene check.

# The paper's four joint metrics (Table 1), on the generated skeleton motion at 20 fps.
# Fraction of frame transitions in which a foot in ground contact slides faster than 0.5 m/s (foot skating).
float32 skate_ratio
# Sum over frames of the lowest joint's height where it is above 0.05 m, metres.
float32 float_m
# Sum over frames of the lowest joint's depth below the ground, metres.
float32 penetrate_m
# Sum over frames of the toe-toe distance where it is below 0.05 m, metres.
float32 clip_m
# True when the rapier ground scene check of the retargeted robot ran.
bool rapier_checked
# Frames in which a robot link penetrates the ground collider.
uint32 rapier_penetrating_frames
# Deepest ground penetration of any robot link, metres.
float32 rapier_max_penetration_m
# Frames in which two robot limbs intersect (arm through torso or head, leg through leg).
uint32 rapier_self_collision_frames
# True when every metric is within the node's gate thresholds (float, penetrate, clip per frame).
bool passed
# Physical reward (higher is better) used to pick the best candidate.
float32 reward
# Which checker produced this report.
string checker
# True when the robot dynamics check ran (a joint-mapped robot: its URDF inertias, at the published rate).
bool dynamics_checked
# True when the robot can do the motion: residual force, zero-moment point and joint torques within the node's dynamics.* thresholds.
bool dynamics_feasible
# Fraction of contact frames whose zero-moment point is more than dynamics.max_zmp_outside_m outside the support polygon.
float32 zmp_outside_fraction
# Fraction of frames whose residual force (what no foot contact explains) is over dynamics.max_residual_fraction of m*g.
float32 residual_over_fraction
# Largest joint torque over its URDF effort limit, any frame (1: at the limit).
float32 max_effort_ratio
# True when the published trajectory went through the balance filter (parameter balance_filter).
bool balance_filtered
