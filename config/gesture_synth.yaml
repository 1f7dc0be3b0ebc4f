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
    wait_for_subscribers: [audio, prosody_labels, gesture_trajectory]  # play once all are up
    wait_timeout_s: 60.0     # ... or after this long without a new one, with a warning

prosody_node:
  ros__parameters:
    model: ''                # model file ('' = the shipped model); read-only
    lag_s: 1.0               # live lag budget [s], 0.2..10; decoder_node warns unless equal
    latency_reserve_s: 0.15  # part of lag_s kept for chunking, transport, processing [s]
    niceness: -10            # threads lowered to this niceness at start (needs root/CAP_SYS_NICE)
    remember_voice: false    # start each stream from the voice the last one heard; read-only
    stamped: true            # audio is AudioDataStamped (false: plain AudioData); read-only
    sample_rate: 16000       # audio rate [Hz] until audio_info arrives (any rate is resampled)
    channels: 1              # interleaved channels until audio_info arrives
    sample_format: S16LE     # PCM format until audio_info arrives
    gap_tolerance_s: 0.1     # stamps this much ahead of the samples so far: a gap, filled [s]
    new_stream_gap_s: 2.0    # a longer stamp jump starts a new stream [s]
    end_idle_s: 0.25         # this long without audio ends the stream, tail out (< lag_s) [s]
    warn_period_s: 2.0       # shortest time between two warnings of a kind [s]

decoder_node:
  ros__parameters:
    model: ''                # model file ('' = the shipped model); read-only
    lag_s: 1.0               # live decoding: commit gestures this long after the speech [s]
    latency_reserve_s: 0.15  # part of lag_s kept for chunking, transport, processing [s]
    niceness: -10            # threads lowered to this niceness at start (needs root/CAP_SYS_NICE)
    remember_voice: false    # start each stream from the voice the last one heard; read-only
    alpha: 0.2               # unit-selection weight of eq. 21, 0..1 (live)
    beta: 0.5                # unit-selection weight of eq. 21 (join cost), 0..1 (live)
    amplitude: 1.0           # gain on the motion around the pool mean pose, 0..2 (live)
    retarget_config: ''      # retargeting YAML ('' = config/retarget.yaml); read-only
    urdf: ''                 # URDF the trajectory is retargeted to ('' = urdf/avatar.urdf)
    max_gap_frames: 400      # frame gaps up to this are filled with the last label
    end_idle_s: 0.5          # this long without labels commits the stream (< lag_s) [s]
    frame_id: ''             # header.frame_id of gesture_trajectory
    warn_period_s: 2.0       # shortest time between two warnings of a kind [s]

player_node:
  ros__parameters:
    urdf: ''                 # URDF whose joints are published and limits enforced
    publish_rate_hz: 50.0    # joint_states rate [Hz], 1..1000
    blend_s: 0.4             # blend between rest and a trajectory [s], 0..10
    rest_pose: ''            # the arms' one rest pose file ('' = config/rest_pose.yaml); read-only
    frame_id: ''             # header.frame_id of joint_states
    delay_s: 0.0             # play trajectories this long after their stamps [s]: the launch
                             # files set it to audio_player's playout_delay_s when it plays
    warn_period_s: 2.0       # shortest time between two warnings about bad trajectories [s]

gesture_pipeline:
  ros__parameters:
    model: ''                # model file ('' = the shipped model); read-only
    timing: live             # live (bounded lag) or utterance (plan each utterance whole)
    lag_s: 1.0               # live decoding lag [s]
    latency_reserve_s: 0.15  # part of lag_s kept for chunking, transport, processing [s]
    niceness: -10            # threads lowered to this niceness at start (needs root/CAP_SYS_NICE)
    max_utterance_s: 30.0    # utterance timing: plan at the latest after this much audio [s]
    context_s: 30.0          # utterance timing: plan after this much earlier speech [s]; read-only
    remember_voice: false    # live: start each stream from the voice the last one heard; read-only
    alpha: 0.2               # unit-selection weight of eq. 21, 0..1 (live)
    beta: 0.5                # unit-selection weight of eq. 21 (join cost), 0..1 (live)
    amplitude: 1.0           # gain on the motion around the pool mean pose, 0..2 (live)
    retarget_config: ''      # retargeting YAML ('' = config/retarget.yaml); read-only
    urdf: ''                 # URDF ('' = urdf/avatar.urdf); read-only
    frame_id: ''             # header.frame_id of gesture_trajectory
    stamped: true            # audio is AudioDataStamped (false: plain AudioData); read-only
    sample_rate: 16000       # audio rate [Hz] until audio_info arrives
    channels: 1              # interleaved channels until audio_info arrives
    sample_format: S16LE     # PCM format until audio_info arrives
    gap_tolerance_s: 0.1     # stamps this much ahead of the samples so far: a gap, filled [s]
    new_stream_gap_s: 2.0    # a longer stamp jump starts a new stream [s]
    end_idle_s: 0.25         # this long without audio ends the stream, tail out (< lag_s) [s]
    warn_period_s: 2.0       # shortest time between two warnings of a kind [s]

speech_gestures:
  ros__parameters:
    model: ''                # model file ('' = the shipped model); read-only
    urdf: ''                 # URDF the motion is retargeted to ('' = urdf/avatar.urdf)
    retarget_config: ''      # retargeting YAML ('' = config/retarget.yaml); read-only
    tts: espeak-ng           # espeak-ng, or "command:<command line with {wav} {text} {voice}>"
    voice: en-us             # TTS voice of goals that name none (live)
    rate_wpm: 160            # espeak-ng speaking rate [words/min], 80..450 (live)
    sample_rate: 22050       # rate of the published audio [Hz]
    chunk_ms: 20.0           # length of one AudioDataStamped chunk [ms]
    blend_s: 0.4             # rise from / return to rest, blend to rest on cancel [s]
    gap_s: 0.3               # rest between queued utterances [s]
    lead_s: 0.2              # an utterance that can start at once starts this long after [s]
    context_s: 30.0          # plan each utterance after this much earlier speech [s]; read-only
    rest_pose: ''            # the arms' one rest pose file ('' = config/rest_pose.yaml); read-only
    frame_id: ''             # header.frame_id of audio and gesture_trajectory
    wait_for_subscribers: [gesture_trajectory]  # offer `say` once the player is up
    wait_timeout_s: 60.0     # ... or after this long without a new one, with a warning

audio_player:
  ros__parameters:
    device: ''               # output device ('' = the default; python -m sounddevice lists them)
    playout_delay_s: 0.25    # a chunk is heard this long after its stamp (+ lag_s) [s]; the
                             # launch files pass their playout_delay (player_node's delay_s)
    output_latency_s: 0.1    # output buffer asked of the device [s], under playout_delay_s
    lag_s: 1.0               # the live chain's motion follows its speech by decoder_node's
                             # lag_s: the same value (say_to_rviz sets 0: no lag there)
    stamped: true            # audio is AudioDataStamped (false: AudioData, timed on arrival)
    sample_rate: 16000       # audio rate [Hz] until audio_info arrives
    channels: 1              # interleaved channels until audio_info arrives (mixed to mono)
    sample_format: S16LE     # PCM format until audio_info arrives
    diagnostics_period_s: 1.0  # period of diagnostics (latency, played, dropped) [s]
    warn_period_s: 2.0       # shortest time between two warnings of a kind [s]
