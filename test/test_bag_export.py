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

"""The rosbag2 export: read back with rosbags' own Reader, every topic as promised."""

import pathlib

import numpy as np
from numpy.testing import assert_allclose
import pytest
from scipy.spatial.transform import Rotation

from conftest import require
from gesture_synth.outputs import bag as bag_export
from gesture_synth.audio.io import pcm_to_float
from gesture_synth.errors import ParameterError
from gesture_synth.robot.kinematics import forward_kinematics, load_urdf
from gesture_synth.motion.trajectory import Trajectory

rosbags = require('rosbags', 'pip install -e ".[bag]"')
from rosbags.interfaces import QosDurability  # noqa: E402
from rosbags.rosbag2 import Reader  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[1]
URDF = str(REPO / 'urdf' / 'avatar.urdf')
SR = 16000
START = 1_700_000_000 * 10**9


@pytest.fixture(scope='module')
def model():
    """Return the avatar's kinematic model."""
    return load_urdf(URDF)


def wave_trajectory(model, duration_s: float) -> Trajectory:
    """Return smooth motion of every joint, at 30 fps, inside the joints' limits."""
    t = np.arange(0.0, duration_s + 1e-9, 1 / 30)
    phase = np.arange(len(model.joint_names))
    q = 0.4 + 0.3 * np.sin(2 * np.pi * 0.7 * t[:, None] + phase)
    return Trajectory(model.joint_names, t, q)


def read_all(path) -> dict:
    """Return {topic: [(timestamp, message)]} and the connections of a bag."""
    store = bag_export.typestore()
    out = {}
    with Reader(path) as reader:
        conns = {c.topic: c for c in reader.connections}
        for conn, stamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append((stamp, store.deserialize_cdr(raw,
                                                                                conn.msgtype)))
    return out, conns


@pytest.fixture(scope='module')
def bag(model, tmp_path_factory):
    """Write a 2.5 s performance with a known trajectory and speech; return what it holds."""
    rng = np.random.default_rng(20161011)
    duration = 2.5
    y = (0.5 * rng.uniform(-1, 1, int(duration * SR))).astype(np.float32)
    traj = wave_trajectory(model, duration)
    path = bag_export.export_bag(tmp_path_factory.mktemp('bag') / 'perf', traj, (y, SR),
                                 urdf_path=URDF, rate_hz=50, start_ns=START)
    msgs, conns = read_all(path)
    return {'path': path, 'y': y, 'traj': traj, 'msgs': msgs, 'conns': conns,
            'duration': duration}


def test_topics_types_and_storage(bag):
    assert (bag['path'] / 'metadata.yaml').is_file()
    assert list(bag['path'].glob('*.mcap'))
    types = {t: c.msgtype for t, c in bag['conns'].items()}
    assert types == bag_export.TOPICS
    for topic, conn in bag['conns'].items():
        durability = conn.ext.offered_qos_profiles[0].durability
        latched = topic in ('/robot_description', '/tf_static', '/audio_info')
        assert (durability == QosDurability.TRANSIENT_LOCAL) == latched, topic


def test_joint_states_count_names_and_values(bag, model):
    js = bag['msgs']['/joint_states']
    assert len(js) == round(bag['duration'] * 50)
    stamps = np.array([s for s, _ in js])
    assert_allclose(np.diff(stamps), 2e7, atol=1)
    assert stamps[0] == START
    header_ns = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in js]
    assert header_ns == stamps.tolist()
    for _, m in js:
        assert list(m.name) == model.joint_names
    times = (stamps - START) / 1e9
    pos = np.stack([m.position for _, m in js])
    assert_allclose(pos, bag['traj'].sample(times), atol=1e-12)
    vel = np.stack([m.velocity for _, m in js])
    assert_allclose(vel[1:-1], (pos[2:] - pos[:-2]) / 0.04, atol=1e-9)


def test_tf_matches_forward_kinematics(bag, model):
    tf = bag['msgs']['/tf']
    js = bag['msgs']['/joint_states']
    assert len(tf) == len(js)
    moving = {j.name: j for j in model.joints if j.type != 'fixed'}
    k = len(tf) // 2
    msg = tf[k][1]
    assert {(t.header.frame_id, t.child_frame_id) for t in msg.transforms} == {
        (j.parent, j.child) for j in moving.values()}
    # chain the transforms from the root and compare with FK of the joint state
    poses = forward_kinematics(model, dict(zip(js[k][1].name, js[k][1].position)))
    static = bag['msgs']['/tf_static'][0][1]
    local = {}
    for t in list(msg.transforms) + list(static.transforms):
        m = np.eye(4)
        r = t.transform.rotation
        m[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
        v = t.transform.translation
        m[:3, 3] = [v.x, v.y, v.z]
        local[t.child_frame_id] = (t.header.frame_id, m)
    for link in ('left_hand', 'right_hand', 'head'):
        chain, frame = np.eye(4), link
        while frame in local:
            parent, m = local[frame]
            chain, frame = m @ chain, parent
        assert frame == model.root
        assert_allclose(chain, poses[link], atol=1e-9)


def test_static_and_latched_topics(bag, model):
    static = bag['msgs']['/tf_static']
    assert len(static) == 1
    fixed = {(j.parent, j.child) for j in model.joints if j.type == 'fixed'}
    assert {(t.header.frame_id, t.child_frame_id) for t in static[0][1].transforms} == fixed
    desc = bag['msgs']['/robot_description']
    assert len(desc) == 1
    assert desc[0][1].data == pathlib.Path(URDF).read_text(encoding='utf-8')
    info = bag['msgs']['/audio_info']
    assert len(info) == 1
    i = info[0][1]
    assert (i.channels, i.sample_rate, i.sample_format) == (1, SR, 'S16LE')


def test_audio_chunks_cover_the_samples(bag):
    audio = bag['msgs']['/audio']
    assert len(audio) == int(np.ceil(bag['duration'] / 0.1))
    decoded = np.concatenate([pcm_to_float(m.audio.data.tobytes(), 'S16LE', 1)
                              for _, m in audio])
    assert len(decoded) == len(bag['y'])
    assert_allclose(decoded, bag['y'], atol=1 / 2 ** 14)
    starts = np.array([s for s, _ in audio])
    assert_allclose((starts - START) / 1e9, np.arange(len(audio)) * 0.1, atol=1e-9)


def test_zeggs_motion_exports(model, zeggs, tmp_path):
    from gesture_synth.audio.io import load_speech
    from gesture_synth.motion.bvh import read_bvh
    from gesture_synth.motion.arm import arm_motion
    from gesture_synth.robot.retarget import Retargeter
    retarget = Retargeter.from_yaml(REPO / 'config' / 'retarget.yaml', URDF)
    traj = retarget.apply(arm_motion(read_bvh(zeggs['bvh'])).to_trajectory())
    y, sr = load_speech(zeggs['wav'])
    y = y[:3 * sr]
    path = bag_export.export_bag(tmp_path / 'z', traj, (y, sr), urdf_path=URDF, rate_hz=25)
    msgs, _ = read_all(path)
    assert len(msgs['/joint_states']) == 75
    pos = np.stack([m.position for _, m in msgs['/joint_states']])
    lower = np.array([model.joint(n).lower for n in model.joint_names])
    upper = np.array([model.joint(n).upper for n in model.joint_names])
    assert np.all((pos >= lower - 1e-9) & (pos <= upper + 1e-9))
    assert np.ptp(pos, axis=0).max() > 0.05  # it moves


def test_bad_inputs_are_refused(model, tmp_path):
    traj = wave_trajectory(model, 1.0)
    y = np.zeros(SR, dtype=np.float32)
    (tmp_path / 'exists').mkdir()
    with pytest.raises(ParameterError, match='exists already'):
        bag_export.export_bag(tmp_path / 'exists', traj, (y, SR), urdf_path=URDF)
    with pytest.raises(ParameterError, match='rate_hz'):
        bag_export.export_bag(tmp_path / 'a', traj, (y, SR), urdf_path=URDF, rate_hz=0)
    bvh_named = Trajectory(['LeftArm_Zrotation'], [0.0], [[0.0]])
    with pytest.raises(ParameterError, match='retarget'):
        bag_export.export_bag(tmp_path / 'b', bvh_named, (y, SR), urdf_path=URDF)
    with pytest.raises(ParameterError, match='mono'):
        bag_export.export_bag(tmp_path / 'c', traj, (np.zeros((2, 10)), SR), urdf_path=URDF)


@pytest.mark.slow
def test_export_bag_command(zeggs, tmp_path, model):
    from gesture_synth import cli
    from test_render import speech_clip, tiny_model
    model_path = tiny_model(zeggs, tmp_path)
    wav = speech_clip(zeggs, tmp_path / 'clip.wav', 5.0, 7.0)
    for extra, name in (([], 'hsmm'), (['--baseline'], 'base')):
        assert cli.main(['export-bag', str(wav), '-m', str(model_path), '-o',
                         str(tmp_path / name), '--rate', '20'] + extra) == 0
        msgs, _ = read_all(tmp_path / name)
        assert len(msgs['/joint_states']) == 40
        assert list(msgs['/joint_states'][0][1].name) == model.joint_names


def test_long_bag_is_written_in_windows_in_time_order(model, tmp_path):
    """A performance over several write windows: every message once, in time order."""
    duration = 2.5 * bag_export.WINDOW_SAMPLES / 50
    rng = np.random.default_rng(7)
    y = (0.5 * rng.uniform(-1, 1, int(duration * SR))).astype(np.float32)
    traj = wave_trajectory(model, duration)
    path = bag_export.export_bag(tmp_path / 'long', traj, (y, SR), urdf_path=URDF,
                                 rate_hz=50, start_ns=START)
    with Reader(path) as reader:
        stamps = [stamp for _, stamp, _ in reader.messages()]
    assert stamps == sorted(stamps)
    msgs, _ = read_all(path)
    js = msgs['/joint_states']
    assert len(js) == len(msgs['/tf']) == round(duration * 50)
    pos = np.stack([m.position for _, m in js])
    assert_allclose(pos, traj.sample((np.array([s for s, _ in js]) - START) / 1e9),
                    atol=1e-12)
    pcm = np.concatenate([m.audio.data for _, m in msgs['/audio']])
    assert_allclose(pcm_to_float(pcm.tobytes(), 'S16LE', 1), y, atol=1 / 32767)


def raw_messages(path) -> list:
    """Return every (topic, stamp, serialized bytes) of a bag, in the order written."""
    with Reader(path) as reader:
        return [(conn.topic, stamp, bytes(raw)) for conn, stamp, raw in reader.messages()]


@pytest.mark.slow
@pytest.mark.parametrize('baseline', [False, True], ids=['hsmm', 'baseline'])
def test_performance_read_in_blocks_writes_the_whole_array_bag(zeggs, tmp_path, baseline):
    """performance_trajectory plans with plan_file; export_bag takes /audio from the file.

    The bag equals the one of the whole-recording path (load_speech, Synthesizer.plan, the
    samples as an array) message for message: same topics, stamps and bytes. The ZEGGS
    take (69 s) spans two read blocks of audio_blocks.
    """
    from gesture_synth.audio.io import load_speech
    from gesture_synth.performance import baseline_motion, performance_trajectory
    from gesture_synth.robot.retarget import avatar_retargeter
    from gesture_synth.synthesis.synthesizer import Synthesizer
    retargeter, urdf = avatar_retargeter(None, None)
    y, sr = load_speech(zeggs['wav'])
    synth = Synthesizer.load(None)
    traj = (baseline_motion(synth, len(y) / sr, 3) if baseline else
            synth.plan(y, sr).trajectory)
    bag_export.export_bag(tmp_path / 'whole', retargeter.apply(traj), (y, sr),
                          urdf_path=str(urdf), start_ns=START)
    blocks, n_samples, _ = performance_trajectory(zeggs['wav'], baseline=baseline, seed=3)
    bag_export.export_bag(tmp_path / 'blocks', blocks, zeggs['wav'], urdf_path=str(urdf),
                          start_ns=START, n_samples=n_samples)
    assert n_samples == len(y)
    whole, blocks = raw_messages(tmp_path / 'whole'), raw_messages(tmp_path / 'blocks')
    assert len(blocks) == len(whole)
    assert blocks == whole


def test_speech_file_audio_equals_its_samples(model, zeggs, tmp_path):
    """A speech file as export_bag's audio: the /audio of load_audio's samples, counted."""
    from gesture_synth.audio.io import load_audio
    from test_render import speech_clip
    wav = speech_clip(zeggs, tmp_path / 'clip.wav', 5.0, 7.5)
    y, sr = load_audio(wav)
    traj = wave_trajectory(model, 2.0)
    bag_export.export_bag(tmp_path / 'a', traj, (y, sr), urdf_path=URDF, start_ns=START)
    bag_export.export_bag(tmp_path / 'f', traj, wav, urdf_path=URDF, start_ns=START)
    assert raw_messages(tmp_path / 'f') == raw_messages(tmp_path / 'a')
    for wrong in (len(y) + 1, len(y) - 1):
        with pytest.raises(ParameterError, match='changed while|more than'):
            bag_export.export_bag(tmp_path / f'g{wrong}', traj, wav, urdf_path=URDF,
                                  start_ns=START, n_samples=wrong)
