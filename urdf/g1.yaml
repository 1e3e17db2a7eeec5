# Unitree G1 29-DOF (rev 1.0) from example-robot-data 6.0.0 (BSD-3-Clause; upstream unitree_ros).
# HumanML3D t2m joint -> G1 link, with IK weights (docs/robot.md, "Real robots through joint maps").
urdf: example-robot-data:robots/g1_description/urdf/g1_29dof_rev_1_0.urdf
root_link: pelvis
bodies:
  # The pelvis and chest frames (hip line + spine1, shoulder line + neck; ik::human_frame) keep
  # the trunk's lean where the human has it: in the waist, not split into pelvis back + waist at
  # its limit.
  pelvis:         {link: pelvis, position: 1.0, orientation: 0.3}
  # Hips and shoulders are rigid segments by default (the robot's own offsets, turned with the
  # human pelvis / chest frames): the G1's hips sit 13 cm below its pelvis frame.
  left_hip:       {link: left_hip_roll_link, position: 1.0}
  right_hip:      {link: right_hip_roll_link, position: 1.0}
  left_knee:      {link: left_knee_link, position: 1.0}
  right_knee:     {link: right_knee_link, position: 1.0}
  left_ankle:     {link: left_ankle_roll_link, position: 1.0, orientation: 0.3}
  right_ankle:    {link: right_ankle_roll_link, position: 1.0, orientation: 0.3}
  # torso_link's frame is at the waist joints: the chest point is above it.
  spine3:         {link: torso_link, position: 1.0, orientation: 0.1, offset_m: [0.0, 0.0, 0.2]}
  left_shoulder:  {link: left_shoulder_roll_link, position: 1.0}
  right_shoulder: {link: right_shoulder_roll_link, position: 1.0}
  left_elbow:     {link: left_elbow_link, position: 1.0}
  right_elbow:    {link: right_elbow_link, position: 1.0}
  left_wrist:     {link: left_wrist_yaw_link, position: 1.0}
  right_wrist:    {link: right_wrist_yaw_link, position: 1.0}
feet: {left: left_ankle_roll_link, right: right_ankle_roll_link}
# A planted foot's yaw weighs 0.03 of its tilt: the G1's ankle roll (+-15 degrees) cannot follow a
# knee beside the foot's line with the sole flat, so the foot turns a little instead (real 012314:
# the right knee 10.9 cm off its target at 1, 9.6 cm at 0.03 with the planted feet within 6
# degrees of the human's heel-toe line; at 0 the yaw is free and one foot turns 71 degrees).
stance: {yaw: 0.03}
