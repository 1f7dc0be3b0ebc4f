# Copyright 2026 gesture_synth maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""A performance as a rosbag2 (MCAP storage), to replay in RViz without running the model.

Written with the pure-Python ``rosbags`` library (no ROS installation needed), in the ROS 2
Jazzy type definitions:

- ``/joint_states`` (sensor_msgs/msg/JointState): every moving URDF joint at ``rate_hz``;
- ``/tf`` (tf2_msgs/msg/TFMessage): per joint-state sample, each moving joint's parent →
  child transform from the URDF's forward kinematics (what robot_state_publisher sends);
- ``/tf_static``: the fixed joints' transforms, once;
- ``/robot_description`` (std_msgs/msg/String): the URDF text, once;
- ``/audio`` (audio_common_msgs/msg/AudioDataStamped): the speech as raw S16LE chunks;
- ``/audio_info`` (audio_common_msgs/msg/AudioInfo): its format, once.

The once-only topics are offered with transient-local durability in the bag's metadata, so
``ros2 bag play`` latches them for late subscribers (RViz's RobotModel display).
"""

import logging
import math
import pathlib
import time

import numpy as np
from scipy.spatial.transform import Rotation

from gesture_synth.audio.io import float_to_pcm16
from gesture_synth.errors import OutputError, ParameterError
from gesture_synth.robot.kinematics import forward_kinematics, load_urdf
from gesture_synth.outputs.video import joint_matrix
from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.outputs.speech_source import speech_source

logger = logging.getLogger(__name__)

#: The audio_common_msgs types (ros-drivers/audio_common, ROS 2), as .msg text.
AUDIO_MSGS = {
    'audio_common_msgs/msg/AudioData': 'uint8[] data\n',
    'audio_common_msgs/msg/AudioDataStamped': ('std_msgs/Header header\n'
                                               'audio_common_msgs/AudioData audio\n'),
    'audio_common_msgs/msg/AudioInfo': ('uint8 channels\nuint32 sample_rate\n'
                                        'string sample_format\nuint32 bitrate\n'
                                        'string coding_format\n'),
}
#: Topic -> message type of everything the bag holds.
TOPICS = {'/joint_states': 'sensor_msgs/msg/JointState', '/tf': 'tf2_msgs/msg/TFMessage',
          '/tf_static': 'tf2_msgs/msg/TFMessage', '/robot_description': 'std_msgs/msg/String',
          '/audio': 'audio_common_msgs/msg/AudioDataStamped',
          '/audio_info': 'audio_common_msgs/msg/AudioInfo'}
#: Topics published once and latched (transient-local durability).
LATCHED = frozenset({'/tf_static', '/robot_description', '/audio_info'})
#: Joint-state samples whose messages are built and written together (bounded memory).
WINDOW_SAMPLES = 500
#: Raw PCM format of the /audio chunks (a name of audio_io.PCM_FORMATS).
SAMPLE_FORMAT = 'S16LE'


#: How to get rosbags, the one package the bag needs beyond the runtime dependencies.
ROSBAGS_HINT = ("pip install 'gesture_synth[bag]' (the `bag` extra), or rosdep key "
                'python3-rosbags-pip')


def require_rosbags() -> None:
    """Raise OutputError in one line, naming the ``bag`` extra, if rosbags is missing.

    Called before any work, so that a missing optional package does not surface as a
    traceback after the synthesis.
    """
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise OutputError(f'writing a bag needs the rosbags package, which is not installed: '
                          f'{ROSBAGS_HINT}') from None


def typestore():
    """Return the ROS 2 Jazzy typestore with the audio_common_msgs types registered."""
    require_rosbags()
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name, text in AUDIO_MSGS.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def _qos(latched: bool):
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    infinite = QosTime(2147483647, 4294967295)  # rmw's "infinite" duration
    return Qos(QosHistory.KEEP_LAST, 1 if latched else 10, QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
               infinite, infinite, QosLiveliness.AUTOMATIC, infinite, False)


def joint_transforms(model, q: np.ndarray) -> list:
    """Return each joint's parent → child transform for T configurations.

    Parameters
    ----------
    model : KinematicModel
    q : np.ndarray [shape=(T, len(model.joint_names)), rad]

    Returns
    -------
    list of (UrdfJoint, np.ndarray [shape=(T, 4, 4)])
        Every joint of the URDF, fixed ones included, in tree order.
    """
    poses = forward_kinematics(model, np.atleast_2d(q))
    return [(j, np.linalg.inv(poses[j.parent]) @ poses[j.child]) for j in model.joints]


class _Messages:
    """Builds the rosbags message objects of one typestore."""

    def __init__(self, store):
        self.store, self.t = store, store.types

    def stamp(self, ns: int):
        return self.t['builtin_interfaces/msg/Time'](sec=int(ns // 10**9),
                                                     nanosec=int(ns % 10**9))

    def header(self, ns: int, frame_id: str = ''):
        return self.t['std_msgs/msg/Header'](stamp=self.stamp(ns), frame_id=frame_id)

    def tf(self, ns: int, items: list):
        """Return a TFMessage of [(parent, child, (4, 4) pose)] stamped ns."""
        t = self.t
        quats = Rotation.from_matrix(np.stack([m[:3, :3] for _, _, m in items])).as_quat()
        return t['tf2_msgs/msg/TFMessage'](transforms=[
            t['geometry_msgs/msg/TransformStamped'](
                header=self.header(ns, parent), child_frame_id=child,
                transform=t['geometry_msgs/msg/Transform'](
                    translation=t['geometry_msgs/msg/Vector3'](*(float(v) for v in m[:3, 3])),
                    rotation=t['geometry_msgs/msg/Quaternion'](*(float(v) for v in quat))))
            for (parent, child, m), quat in zip(items, quats)])

    def joint_state(self, ns: int, names: list, pos: np.ndarray, vel: np.ndarray):
        return self.t['sensor_msgs/msg/JointState'](
            header=self.header(ns), name=list(names), position=np.asarray(pos, np.float64),
            velocity=np.asarray(vel, np.float64), effort=np.zeros(0, np.float64))

    def audio(self, ns: int, pcm: np.ndarray):
        t = self.t
        return t['audio_common_msgs/msg/AudioDataStamped'](
            header=self.header(ns, 'audio'),
            audio=t['audio_common_msgs/msg/AudioData'](
                data=np.frombuffer(pcm.astype('<i2').tobytes(), dtype=np.uint8)))

    def audio_info(self, sr: int):
        return self.t['audio_common_msgs/msg/AudioInfo'](
            channels=1, sample_rate=int(sr), sample_format=SAMPLE_FORMAT,
            bitrate=int(sr) * 16, coding_format='wave')


def _check(out_dir, trajectory, audio, rate_hz, chunk_s, n_samples):
    out_dir = pathlib.Path(out_dir)
    if out_dir.exists():
        raise ParameterError(f'{out_dir} exists already; rosbag2 writes a new folder: remove '
                             'it or choose another -o.')
    if not (np.isfinite(rate_hz) and 1 <= rate_hz <= 1000):
        raise ParameterError(f'rate_hz={rate_hz!r} must be in [1, 1000] Hz, e.g. 50.')
    if not (np.isfinite(chunk_s) and 0.005 <= chunk_s <= 1.0):
        raise ParameterError(f'chunk_s={chunk_s!r} must be in [0.005, 1] s, e.g. 0.1.')
    if not isinstance(trajectory, Trajectory):
        raise ParameterError(f'trajectory must be a Trajectory, got {type(trajectory)}.')
    return out_dir, speech_source(audio, n_samples)


def export_bag(out_dir, trajectory: Trajectory, audio, *, urdf_path, rate_hz: float = 50.0,
               chunk_s: float = 0.1, start_ns: int = None,
               n_samples: int = None) -> pathlib.Path:
    """Write a performance as a rosbag2 folder in MCAP storage.

    Parameters
    ----------
    out_dir : str or os.PathLike
        Bag folder to create (must not exist).
    trajectory : Trajectory
        Joint angles in URDF joint names [rad] (``Retargeter.apply``); joints it lacks are
        held at 0, a trajectory shorter than the audio holds its last pose.
    audio : (np.ndarray, int) or path
        Mono speech samples [shape=(n,)] in [-1, 1] and their rate [Hz]; or a speech file,
        read block by block at ``WORKING_SR`` as :func:`audio_io.audio_blocks` reads it
        (the samples of ``load_audio``, never held whole: for inputs of any length).
    urdf_path : str
        The robot's URDF (its text goes to /robot_description, its FK to /tf).
    rate_hz : float
        Joint-state and tf rate [Hz]: ``round(duration · rate_hz)`` samples at ``k / rate_hz``.
    chunk_s : float
        Length of one /audio message [s].
    start_ns : int, optional
        Bag time of the speech's first sample [ns since the epoch]; default now.
    n_samples : int, optional
        For a speech file: its length at ``WORKING_SR`` if known (``Plan.audio_s`` times
        ``WORKING_SR``); default: counted by a first read of the file.

    Returns
    -------
    pathlib.Path
        The bag folder.
    """
    require_rosbags()
    from rosbags.rosbag2 import StoragePlugin, Writer
    out_dir, speech = _check(out_dir, trajectory, audio, rate_hz, chunk_s, n_samples)
    sr = speech.sr
    model = load_urdf(urdf_path)
    text = str(urdf_path)
    urdf_text = text if text.lstrip().startswith('<') else pathlib.Path(text).read_text(
        encoding='utf-8')
    start = time.time_ns() if start_ns is None else int(start_ns)
    duration_s = speech.n_samples / sr
    n = max(1, int(round(duration_s * rate_hz)))
    times = np.arange(n) / float(rate_hz)
    q = joint_matrix(model, trajectory, times)
    vel = np.gradient(q, 1.0 / rate_hz, axis=0) if n > 1 else np.zeros_like(q)
    store = typestore()
    make = _Messages(store)
    ns = start + np.rint(times * 1e9).astype(np.int64)
    moving = set(model.joint_names)
    fixed = [(j.parent, j.child, m[0]) for j, m in joint_transforms(model, q[:1])
             if j.name not in moving]
    audio_ns, pcm_chunks = _audio_chunks(speech, chunk_s, start)
    count = 0
    with Writer(out_dir, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {topic: writer.add_connection(topic, msgtype, typestore=store,
                                              offered_qos_profiles=[_qos(topic in LATCHED)])
                 for topic, msgtype in TOPICS.items() if topic != '/tf_static' or fixed}
        latched = [(start, '/robot_description', make.t['std_msgs/msg/String'](data=urdf_text)),
                   (start, '/audio_info', make.audio_info(sr))]
        if fixed:
            latched.append((start, '/tf_static', make.tf(start, fixed)))
        for msgs in _windows(latched, ns, audio_ns, WINDOW_SAMPLES, make, model, q, vel,
                             pcm_chunks, moving):
            for t_ns, topic, msg in msgs:
                writer.write(conns[topic], t_ns, store.serialize_cdr(msg, TOPICS[topic]))
            count += len(msgs)
        if next(pcm_chunks, None) is not None:    # (a file's reader checks its count here)
            raise ParameterError(f'the audio holds more than {speech.n_samples} samples.')
    logger.info('wrote %d messages over %.2f s to %s', count, duration_s, out_dir)
    return out_dir


def _audio_chunks(speech, chunk_s: float, start: int):
    """Return the /audio chunks' stamps [ns] and an iterator over them as int16 PCM."""
    sr = speech.sr
    step = max(1, int(round(chunk_s * sr)))
    stamps = np.array([start + int(round(k * step / sr * 1e9))
                       for k in range(math.ceil(speech.n_samples / step))], dtype=np.int64)
    return stamps, (float_to_pcm16(c) for c in speech.chunks(step))


def _windows(first: list, ns: np.ndarray, audio_ns: np.ndarray, size: int, make, model, q,
             vel, pcm_chunks, moving):
    """Yield the time-ordered messages of consecutive windows of ``size`` joint samples.

    Each window holds every message stamped before its last joint sample's successor, so
    windows follow each other in time and only one window's messages, transforms and
    forward kinematics are in memory at once (a 2 h bag built whole took over 7 GB).
    ``pcm_chunks`` yields the /audio chunks in order, one per stamp of ``audio_ns``.
    """
    a = 0
    for lo in range(0, len(ns), size):
        hi = min(lo + size, len(ns))
        msgs = list(first) if lo == 0 else []
        dyn = [(j, m) for j, m in joint_transforms(model, q[lo:hi]) if j.name in moving]
        for i in range(lo, hi):
            t = int(ns[i])
            state = make.joint_state(t, model.joint_names, q[i], vel[i])
            msgs.append((t, '/joint_states', state))
            if dyn:
                msgs.append((t, '/tf', make.tf(t, [(j.parent, j.child, m[i - lo])
                                                   for j, m in dyn])))
        b = len(audio_ns) if hi == len(ns) else int(np.searchsorted(audio_ns, ns[hi]))
        msgs += [(int(audio_ns[k]), '/audio', make.audio(int(audio_ns[k]), next(pcm_chunks)))
                 for k in range(a, b)]
        a = b
        msgs.sort(key=lambda m: m[0])
        yield msgs
