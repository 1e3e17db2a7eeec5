# Where the time of one goal went, seconds.

# From receipt to the start of generation (waiting in the queue).
float64 queue_s
# Motion generation, all candidates.
float64 generate_s
# Retargeting to the robot, all candidates.
float64 retarget_s
# Physics checks, all candidates.
float64 check_s
# From receipt to publication.
float64 total_s
