# ROS 2 parameter file of the gesture_synth nodes (ros2 run ... --ros-args --params-file, or
# the launch files). Top-level keys are node names. Topics are not parameters: remap them
# (audio, audio_info, prosody_labels, gesture_trajectory, joint_states are the defaults).
# Units: seconds, Hz, radians. '' for a path means the file shipped in the package share.

audio_source:
  ros__parameters:
    file: ''                 # WAV/FLAC to play (the launch files pass their `wav` argument)
    chunk_ms: 20.0           # length of one AudioDataStamped chunk [ms]
    loop: false              # start again at the end of the file
    rate_factor: 1.0         # playback speed (1 = real time; tests use more)
    frame_id: audio          # header.frame_id of the chunks

prosody_node:
  ros__parameters:
    model: ''                # model file ('' = the shipped model)
    sample_rate: 16000       # working rate the audio is resampled to [Hz]
    hop_s: 0.025             # prosody frame shift, the HSMM time step [s]

decoder_node:
  ros__parameters:
    model: ''                # model file ('' = the shipped model)
    lag_s: 1.0               # live decoding: commit gestures this long after the speech [s]
    alpha: 0.2               # unit-selection weight of the rhythm cost (eq. 21)
    beta: 0.5                # unit-selection weight of the join cost (eq. 21)
    amplitude: 1.0           # gain on the motion around the neutral pose
    retarget_config: ''      # retargeting YAML ('' = config/retarget.yaml)
    urdf: ''                 # URDF the trajectory is retargeted to ('' = urdf/avatar.urdf)

player_node:
  ros__parameters:
    urdf: ''                 # URDF whose joints are published and limits enforced
    publish_rate_hz: 50.0    # joint_states rate [Hz], 1..1000
    blend_s: 0.4             # blend between rest and a trajectory [s], 0..10
    rest: [0.0]              # rest pose, one angle per URDF joint; [0.0] = all zero
    frame_id: ''             # header.frame_id of joint_states
    warn_period_s: 2.0       # shortest time between two warnings about bad trajectories [s]

gesture_pipeline:
  ros__parameters:
    model: ''                # model file ('' = the shipped model)
    lag_s: 1.0               # live decoding lag [s]
    alpha: 0.2               # unit-selection weight of the rhythm cost (eq. 21)
    beta: 0.5                # unit-selection weight of the join cost (eq. 21)
    amplitude: 1.0           # gain on the motion around the neutral pose
    retarget_config: ''      # retargeting YAML ('' = config/retarget.yaml)
    urdf: ''                 # URDF ('' = urdf/avatar.urdf)
    publish_rate_hz: 50.0    # joint_states rate [Hz]
    blend_s: 0.4             # blend between rest and a trajectory [s]
