# The arms' rest pose [rad] by URDF joint (urdf/avatar.urdf): where player_node holds them
# when idle, where speech_gestures' utterances rise from and return to, where dynamixel_arms
# moves slowly on its watchdog and at shutdown, and where `gesture-synth say` rests. Every
# one of them reads this file (their `rest_pose` parameter, '' = this file; the launch files
# pass one `rest_pose:=` to all), so the arms have one rest pose. A joint not named rests
# at 0. The servos' limits (config/dynamixel.yaml) must hold it.
rest_pose:
  left_shoulder_pitch: 0.0
  left_shoulder_roll: 0.1
  left_shoulder_yaw: 0.0
  left_elbow: 0.3
  left_forearm_roll: 0.0
  right_shoulder_pitch: 0.0
  right_shoulder_roll: 0.1
  right_shoulder_yaw: 0.0
  right_elbow: 0.3
  right_forearm_roll: 0.0
