# PAL Robotics TALOS (reduced model, 32 joints) from example-robot-data 6.0.0 (BSD-3-Clause),
# with the feet given by its sole frames, the usual ROS humanoid convention: a second map of the
# same robot, no code. `left_sole_link` / `right_sole_link` carry no collision geometry: they are
# fixed 10.7 cm under `leg_left_6_link` / `leg_right_6_link`, whose geometry is then the feet's
# (robot::joint_map::foot_geometry_link), and the frames stay the soles (JointMap::soles).
urdf: example-robot-data:robots/talos_data/robots/talos_reduced.urdf
root_link: base_link
bodies:
  pelvis:         {link: base_link, position: 1.0, orientation: 0.1}
  left_hip:       {link: leg_left_3_link, position: 1.0}
  right_hip:      {link: leg_right_3_link, position: 1.0}
  left_knee:      {link: leg_left_4_link, position: 1.0}
  right_knee:     {link: leg_right_4_link, position: 1.0}
  left_ankle:     {link: leg_left_6_link, position: 1.0, orientation: 0.1}
  right_ankle:    {link: leg_right_6_link, position: 1.0, orientation: 0.1}
  # torso_2_link's frame is at the waist joints: the chest point is above it.
  spine3:         {link: torso_2_link, position: 1.0, offset_m: [0.0, 0.0, 0.25]}
  left_shoulder:  {link: arm_left_2_link, position: 1.0}
  right_shoulder: {link: arm_right_2_link, position: 1.0}
  left_elbow:     {link: arm_left_4_link, position: 1.0}
  right_elbow:    {link: arm_right_4_link, position: 1.0}
  left_wrist:     {link: arm_left_7_link, position: 1.0}
  right_wrist:    {link: arm_right_7_link, position: 1.0}
feet: {left: left_sole_link, right: right_sole_link}
