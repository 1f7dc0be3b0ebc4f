# Retargeting of the model's arm channels (BVH Euler angles, radians) to the avatar's URDF
# joints; read by gesture_synth.robot.retarget.Retargeter.from_yaml (see it for the maths).

# URDF whose joint limits clamp the result (relative to this file's package share, or
# absolute). The nodes pass their own `urdf` parameter instead.
urdf: urdf/avatar.urdf

# Gain on the motion around `neutral` (1 = as the model made it, 0 = hold the neutral pose).
amplitude: 1.0

# One entry per arm. upper_arm / forearm: the BVH joints (the model's channel names are
# <joint>_<axis>rotation). bone_axis: direction of the child's OFFSET in the BVH zero pose,
# in BVH axes (x = the character's left, y = up, z = forward). In the ZEGGS skeleton the
# zero pose is a T-pose: LeftForeArm OFFSET (28.7, 0, 0) and LeftHand OFFSET
# (25.7, -0.6, -0.3) point along +X, RightForeArm (-29.6, 0, 0) and RightHand (-22.9, 0, 0)
# along -X. The URDF's zero pose hangs the arms down. shoulder: the three URDF joints of the
# shoulder, root to hand; elbow, forearm_roll: the next two.
chains:
  left:
    upper_arm: LeftArm
    forearm: LeftForeArm
    bone_axis: [1.0, 0.0, 0.0]
    shoulder: [left_shoulder_pitch, left_shoulder_roll, left_shoulder_yaw]
    elbow: left_elbow
    forearm_roll: left_forearm_roll
  right:
    upper_arm: RightArm
    forearm: RightForeArm
    bone_axis: [-1.0, 0.0, 0.0]
    shoulder: [right_shoulder_pitch, right_shoulder_roll, right_shoulder_yaw]
    elbow: right_elbow
    forearm_roll: right_forearm_roll

# Per URDF joint: q = sign * scale * angle + offset [rad], where angle is the exact
# decomposition onto the joint's URDF axis (the axis sign is already taken into account);
# neutral [rad] is the pose that amplitude scales around. Omitted keys: sign 1, scale 1,
# offset 0, neutral 0.
joints:
  left_shoulder_pitch: {sign: 1.0, scale: 1.0, offset: 0.0, neutral: 0.20}
  left_shoulder_roll: {sign: 1.0, scale: 1.0, offset: 0.0, neutral: 0.25}
  left_shoulder_yaw: {sign: 1.0, scale: 1.0, offset: 0.0, neutral: 0.0}
  left_elbow: {sign: 1.0, scale: 1.0, offset: 0.0, neutral: 0.80}
  left_forearm_roll: {sign: 1.0, scale: 1.0, offset: 0.0, neutral: 0.0}
  right_shoulder_pitch: {sign: 1.0, scale: 1.0, offset: 0.0, neutral: 0.20}
  right_shoulder_roll: {sign: 1.0, scale: 1.0, offset: 0.0, neutral: 0.25}
  right_shoulder_yaw: {sign: 1.0, scale: 1.0, offset: 0.0, neutral: 0.0}
  right_elbow: {sign: 1.0, scale: 1.0, offset: 0.0, neutral: 0.80}
  right_forearm_roll: {sign: 1.0, scale: 1.0, offset: 0.0, neutral: 0.0}

# Keep each hand link this far [m] outside the collision boxes of `link`: where it would
# enter them (the actor's torso bends and narrows at the waist; the avatar's is a rigid
# box), the shoulder roll swings the arm out just enough. Remove the block to turn it off.
avoid:
  link: torso
  margin: 0.03
