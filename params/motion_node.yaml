# Parameters of motion_node (ROS 2 parameter-file format). Start with
#   motion_node --ros-args --params-file params/motion_node.yaml -p queue_size:=8
# An unknown name or a bad value stops start-up with a message naming it.
motion_node:
  ros__parameters:
    # Model checkpoint directory (model.safetensors, config.json, Mean.npy, Std.npy), loaded once at
    # start-up. Relative paths are from the working directory, like urdf_path: models/default is the
    # shipped fine-tuned model (models/README.md). '' runs the labelled stand-in generator instead.
    model_path: models/default
    # auto | cpu | cuda | cuda:N (auto: the first GPU when libtorch sees one).
    device: auto
    # libtorch CPU threads (0: one per core). 1: the small model's many tiny ops ran several times
    # slower with more threads on a shared 2-core CPU (docs/benchmarks-mdm.md).
    cpu_threads: 1
    # Diffusion sampling steps (1..the checkpoint's diffusion_steps); 0: the checkpoint's
    # `sample_steps` (config.json; 50 for models without one).
    steps: 0
    # ancestral | ddim | dpmpp2m; '': the checkpoint's `sampler` (config.json; ancestral for models
    # without one). docs/results.md "Quality against sampling steps" measures them.
    sampler: ''
    # Classifier-free guidance scale for goals that do not set one; 0: the model's own
    # `guidance_param` (config.json; 2.5 for models/default and for models without one).
    guidance: 0.0
    # Candidates generated per goal, as one batch; the first that passes the gate is sent, else the
    # best. 6: "a person walks forward" passes in 7 of 8 seeds (3: 3 of 5), for ~0.6 s instead of
    # ~0.4 s per goal on one CPU thread (docs/ros.md).
    num_candidates: 6
    # Length of motions asked for on /motion_goal (plain text), seconds (<= 9.8).
    default_duration_s: 4.0
    # Physics gate: a candidate passes when every metric is within these. The joint metrics are
    # eval::physical's (skate ratio; float, penetrate, clip summed over frames), compared per frame
    # (sum / frames); max_rapier_penetration_m bounds the deepest robot link in the rapier ground.
    gate:
      max_skate_ratio: 0.2
      max_float_m: 0.05
      max_penetrate_m: 0.05
      max_clip_m: 0.02
      max_rapier_penetration_m: 0.05
      # Also publish on /motion_trajectory when no candidate passed (always in /motion_result).
      publish_failed: false
      # Also fail a candidate the robot dynamics check finds infeasible (robot_map robots only).
      # Off by default: the check is reported in every PhysicsReport, but the kick's one-legged
      # stances stay ~25 % of contact frames outside the support even after the balance filter,
      # and the gate would reject them (docs/ros.md).
      dynamics: false
    # Robot dynamics check (robot::dynamics, on the robot_map robot's URDF inertias, at the
    # published rate): a frame counts against the motion when its zero-moment point is more than
    # max_zmp_outside_m outside the support polygon, its residual force (what no foot contact
    # explains) is over max_residual_fraction of m*g, or a joint torque is over max_effort_ratio
    # of its URDF effort limit; the motion is feasible when each is on at most
    # allowed_frame_fraction of the frames.
    dynamics:
      max_zmp_outside_m: 0.02
      max_residual_fraction: 0.1
      max_effort_ratio: 1.0
      allowed_frame_fraction: 0.05
    # Prompt coverage (eval::coverage; with a checkpoint that ships captions.json/.npy, as
    # models/default does): an uncovered goal (nearest training caption under cosine 0.70, or the
    # motion classifier not finding the family it names) is served with a warning, or with
    # reject: true failed with the reason before sampling. Every MotionResult says (coverage_*).
    coverage:
      reject: false
    # Friction coefficient between sole and floor (dynamics check and balance filter).
    friction_mu: 0.7
    # On a robot_map robot, publish the balance filter's trajectory (robot::balance: the pelvis
    # path shifted so that the zero-moment point stays in the support polygon, at output_rate_hz);
    # false, or the humanoid: the plain retarget.
    balance_filter: true
    # The balance filter's re-targeting passes (0..=20; more: closer balance, slower).
    balance_passes: 3
    # Goals waiting for the generator at most; more get a BUSY result.
    queue_size: 4
    # The humanoid URDF: the physics gate checks every candidate on it and, without robot_map, it is
    # the robot (published on /robot_description; its movable joints name the trajectory).
    urdf_path: urdf/humanoid.urdf
    # A joint-map file (urdf/g1.yaml: Unitree G1 29-DOF, urdf/talos.yaml; docs/robot.md): retarget
    # onto that map's robot instead. /robot_description then carries its URDF, trajectories,
    # /joint_states and /tf name its joints (URDF order) and root link. '' keeps the humanoid.
    robot_map: ''
    # Rate of /motion_trajectory, /motion_result and the playback, Hz (resampled, joint position
    # and velocity limits held). 0: the motion's own 20 fps.
    output_rate_hz: 0.0
    # Frame of the root poses, the joint trajectories' headers and the /tf parent.
    world_frame: world
    # Frame of /motion_root_trajectory (the floating base's poses): the odometry frame, REP 105.
    odom_frame: odom
    # header.stamp of /motion_trajectory and /motion_root_trajectory (and MotionResult.trajectory):
    # 0 stamps them 0, which a joint_trajectory_controller reads as "start on receipt"; > 0 stamps
    # them the time of publishing plus this many seconds (<= 60), to start them that much later.
    trajectory_lead_s: 0.0
    # Also fill each point's accelerations (central differences of the velocities, like the
    # velocities of the positions). false: positions and velocities only.
    trajectory_accelerations: false
    # Blend from the robot's last joint state (topics.joint_states_in) into each motion over this
    # many seconds (0..10; 0: off): the trajectory's first point is that state at time 0, the
    # motion follows shifted by blend_s (the root trajectory too, holding its first pose). Before
    # any state arrives: no blend, said in the result's status_message.
    blend_s: 0.0
    # Relative names resolve under the node's namespace (-r __ns:=/robot1: /robot1/motion_goal, ...);
    # /diagnostics, /tf and /clock are global. -r from:=to renames any of them (docs/ros.md).
    topics:
      goal: motion_goal
      goal_ex: motion_goal_ex
      trajectory: motion_trajectory
      # trajectory_msgs/MultiDOFJointTrajectory of the root link (floating base) in odom_frame.
      root_trajectory: motion_root_trajectory
      result: motion_result
      diagnostics: /diagnostics
      robot_description: robot_description
      joint_states: joint_states
      tf: /tf
      # The robot's sensor_msgs/JointState, read (best effort, last message) when blend_s > 0. The
      # same name as joint_states (the playback's) is refused with playback and blend_s both on.
      joint_states_in: joint_states
      # rosgraph_msgs/Clock of a simulator, read with use_sim_time.
      clock: /clock
    actions:
      # reindiffuse_msgs/action/GenerateMotion: goals with feedback and cancel (docs/ros.md).
      generate_motion: generate_motion
    qos:
      # reliable | best_effort (the node's goal readers and result writers).
      reliability: reliable
      depth: 10
    # Request/reply layout of the action's and the parameter services: fastdds (rmw_fastrtps_cpp
    # clients, ROS 2's default) or cyclonedds (rmw_cyclonedds_cpp clients, e.g. unitree_ros2 on the
    # G1: RMW_IMPLEMENTATION=rmw_cyclonedds_cpp). One node serves one of them (docs/ros.md).
    service_mapping: fastdds
    # Replay each new trajectory in real time on /joint_states and /tf (for RViz).
    playback: false
    # Period of /diagnostics, seconds.
    diagnostics_period_s: 1.0
    # DDS domain; -1: ROS_DOMAIN_ID, else 0.
    domain_id: -1
    # Discovery on loopback only; also on with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST or ROS_LOCALHOST_ONLY=1.
    localhost_only: false
    # Stamp results, trajectories (with trajectory_lead_s), /diagnostics and the playback with the
    # last topics.clock message (0 before the first) instead of the wall clock, for simulators.
    use_sim_time: false
    stand_in:
      # Seconds the stand-in generator sleeps per candidate, to mimic a model (tests, benchmarks).
      delay_s: 0.0
