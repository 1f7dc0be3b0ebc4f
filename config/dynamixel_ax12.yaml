# Dynamixel servo arms of the avatar on AX servos: two 4-servo arms on one Protocol 1.0 bus
# (AX-18A at the shoulders, AX-12A for the upper-arm yaw and the elbows). The same
# `dynamixel_arms` parameters as config/dynamixel.yaml (see its comments), with
# `protocol: 1.0`; start the node with -p config_file:=<this file>.
# AX servos turn 300 degrees (0..1023, 0.29 degree a tick, 512 = 0 rad here): every limit
# lies inside +-2.61 rad of the horn's centre. Protocol 1.0 has no Bus Watchdog: a killed
# host leaves the servos holding their last goal; the node's exit paths (Ctrl-C, SIGTERM,
# deactivate, shutdown) move to rest and switch the torque off.
dynamixel_arms:
  ros__parameters:
    driver: dynamixel
    protocol: 1.0
    port: /dev/ttyUSB0
    baud: 1000000               # the AX factory setting (Baud Rate 1)
    command_period_s: 0.02      # the control loop: 50 Hz (one SYNC_WRITE + 8 READs)
    watchdog_s: 0.5             # no command for this long -> go to rest
    on_watchdog: relax          # relax | hold
    on_shutdown: relax          # relax | hold
    max_velocity: 3.0           # default per-joint limit, rad/s (AX-12A: 59 rev/min no-load)
    rest_velocity: 0.5          # speed of the slow moves to rest, rad/s
    rest_tolerance: 0.02        # rest reached when every joint is this close, rad
    shutdown_timeout_s: 8.0     # give up the slow move after this long and relax anyway
    profile_velocity: 4.0       # Moving Speed (32), rad/s (0: the servo's top speed)
    reping_period_s: 1.0        # how often a missing servo is pinged again
    latency_timer_ms: 16.0      # USB adapter latency; the reply timeout is 2x this + 2 ms
    bus_watchdog_s: 0.0         # Protocol 1.0 has none (a value here would be ignored)
    joint_names: [left_shoulder_pitch, left_shoulder_roll, left_shoulder_yaw, left_elbow,
                  right_shoulder_pitch, right_shoulder_roll, right_shoulder_yaw, right_elbow]
    joints:
      left_shoulder_pitch:
        {id: 1, model: AX-18A, offset: 0.0, direction: 1, gear_ratio: 1.0,
         lower: -0.9, upper: 1.57}
      left_shoulder_roll:
        {id: 2, model: AX-18A, offset: 0.0, direction: 1, gear_ratio: 1.0,
         lower: -0.2, upper: 1.57}
      left_shoulder_yaw:
        {id: 3, model: AX-12A, offset: 0.0, direction: 1, gear_ratio: 1.0,
         lower: -1.2, upper: 1.2}
      left_elbow:
        {id: 4, model: AX-12A, offset: 0.0, direction: 1, gear_ratio: 1.0,
         lower: 0.0, upper: 2.2}
      right_shoulder_pitch:
        {id: 5, model: AX-18A, offset: 0.0, direction: -1, gear_ratio: 1.0,
         lower: -0.9, upper: 1.57}
      right_shoulder_roll:
        {id: 6, model: AX-18A, offset: 0.0, direction: -1, gear_ratio: 1.0,
         lower: -0.2, upper: 1.57}
      right_shoulder_yaw:
        {id: 7, model: AX-12A, offset: 0.0, direction: -1, gear_ratio: 1.0,
         lower: -1.2, upper: 1.2}
      right_elbow:
        {id: 8, model: AX-12A, offset: 0.0, direction: -1, gear_ratio: 1.0,
         lower: 0.0, upper: 2.2}
