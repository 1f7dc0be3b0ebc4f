# Dynamixel servo arms of the avatar: two 4-servo arms on one Protocol 2.0 bus.
# ROS 2 parameter file of the `dynamixel_arms` lifecycle node; the ROS-free core
# (gesture_synth.robot.dynamixel.config.load_config) reads the same file.
# Angles in radians (URDF joint angles), velocities in rad/s, times in seconds.
# Per joint: id (bus ID), model (ROBOTIS name), offset (servo horn angle from its centre
# at joint angle 0, rad), direction (+1/-1), gear_ratio (servo turns per joint turn),
# lower/upper (joint limits), max_velocity (rad/s, optional). The rest pose is not here:
# the arms have one, config/rest_pose.yaml, shared with player_node (node parameter
# rest_pose, '' = that file).
# Joint angles follow the avatar URDF (urdf/avatar.urdf), whose left and right joints share
# one sign convention: a mirrored servo mounting is `direction: -1`, not mirrored limits.
# The limits here lie inside the URDF's; the node can also intersect them (`urdf:`).
dynamixel_arms:
  ros__parameters:
    driver: dynamixel           # the arm that robot/arm_factory makes
    protocol: 2.0               # 2.0 (X, MX(2.0), XL-320) | 1.0 (AX, MX(1.0)):
                                # config/dynamixel_ax12.yaml
    port: /dev/ttyUSB0
    baud: 1000000
    command_period_s: 0.02      # the control loop: 50 Hz
    watchdog_s: 0.5             # no command for this long -> go to rest
    on_watchdog: relax          # relax (slow move to rest, then torque off) | hold
    on_shutdown: relax          # relax | hold (for arms that must not drop)
    max_velocity: 3.0           # default per-joint limit, rad/s
    rest_velocity: 0.5          # speed of the slow moves to rest, rad/s
    rest_tolerance: 0.02        # rest reached when every joint is this close, rad
    shutdown_timeout_s: 8.0     # give up the slow move after this long and relax anyway
    profile_velocity: 4.0       # servo-side profile velocity, rad/s (0: the servo's limit)
    profile_acceleration: 20.0  # servo-side profile acceleration, rad/s^2 (X/MX only)
    reping_period_s: 1.0        # how often a missing servo is pinged again
    latency_timer_ms: 16.0      # USB adapter latency; the reply timeout is 2x this + 2 ms
    bus_watchdog_s: 0.2         # servo-side: no packet for this long -> the servo stops and
                                # refuses goals until cleared (a killed process); 0 = off;
                                # Protocol 2.0 only
    joint_names: [left_shoulder_pitch, left_shoulder_roll, left_shoulder_yaw, left_elbow,
                  right_shoulder_pitch, right_shoulder_roll, right_shoulder_yaw, right_elbow]
    joints:
      left_shoulder_pitch:
        {id: 1, model: XM430-W350, offset: 0.0, direction: 1, gear_ratio: 1.0,
         lower: -0.9, upper: 1.57}
      left_shoulder_roll:
        {id: 2, model: XM430-W350, offset: 0.0, direction: 1, gear_ratio: 1.0,
         lower: -0.2, upper: 1.57}
      left_shoulder_yaw:
        {id: 3, model: XL430-W250, offset: 0.0, direction: 1, gear_ratio: 1.0,
         lower: -1.2, upper: 1.2}
      left_elbow:
        {id: 4, model: XL430-W250, offset: 0.0, direction: 1, gear_ratio: 1.0,
         lower: 0.0, upper: 2.2}
      right_shoulder_pitch:
        {id: 5, model: XM430-W350, offset: 0.0, direction: -1, gear_ratio: 1.0,
         lower: -0.9, upper: 1.57}
      right_shoulder_roll:
        {id: 6, model: XM430-W350, offset: 0.0, direction: -1, gear_ratio: 1.0,
         lower: -0.2, upper: 1.57}
      right_shoulder_yaw:
        {id: 7, model: XL430-W250, offset: 0.0, direction: -1, gear_ratio: 1.0,
         lower: -1.2, upper: 1.2}
      right_elbow:
        {id: 8, model: XL430-W250, offset: 0.0, direction: -1, gear_ratio: 1.0,
         lower: 0.0, upper: 2.2}
