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

"""The avatar video: poses drawn where forward kinematics puts them, sound as long as it."""

import json
import pathlib
import shutil
import subprocess

import numpy as np
from numpy.testing import assert_allclose
from PIL import Image
import pytest

from conftest import require
from gesture_synth.outputs import drawing as avatar_frames
from gesture_synth.outputs import video as render
from gesture_synth import performance
from gesture_synth.errors import ParameterError
from gesture_synth.robot.kinematics import forward_kinematics, load_urdf
from gesture_synth.motion.trajectory import Trajectory

REPO = pathlib.Path(__file__).resolve().parents[1]
URDF = str(REPO / 'urdf' / 'avatar.urdf')
SR = 16000
#: Shoulder, upper arm 0.29 m, forearm 0.26 m, hand 0.18 m (urdf/avatar.urdf).
SHOULDER = np.array([0.0, 0.20, 0.44])
ARM = 0.29 + 0.26


@pytest.fixture(scope='module')
def model():
    """Return the avatar's kinematic model."""
    return load_urdf(URDF)


def speech(duration_s: float) -> tuple:
    """Return a voiced-like test signal (a 150 Hz tone with a syllable envelope)."""
    t = np.arange(int(round(duration_s * SR))) / SR
    y = 0.3 * np.sin(2 * np.pi * 150 * t) * (0.6 + 0.4 * np.sin(2 * np.pi * 3 * t))
    return y.astype(np.float32), SR


def pose(model, **angles) -> Trajectory:
    """Return a one-sample trajectory holding the given URDF joint angles [rad]."""
    q = np.zeros((1, len(model.joint_names)))
    for name, a in angles.items():
        q[0, model.joint_names.index(name)] = a
    return Trajectory(model.joint_names, [0.0], q)


def colour_at(frame: np.ndarray, xy) -> np.ndarray:
    """Return the RGB at pixel (column, row) as ints."""
    return frame[int(round(xy[1])), int(round(xy[0]))].astype(int)


def draw_one(model, traj: Trajectory, size=(480, 360)) -> tuple:
    """Rasterise the first frame of one track; return (frame, layout)."""
    frame = next(render.render_frames([('pose', traj)], speech(1.0), urdf=model, size=size))
    raster = avatar_frames.FrameRasterizer(model, ['pose'], size, 1.0)
    return frame, raster.layout


def test_known_poses_match_forward_kinematics(model):
    """Independent truth: at shoulder roll π/2 the left arm points along +y, at pitch π/2 +x."""
    up = forward_kinematics(model, {'left_shoulder_roll': np.pi / 2})
    assert_allclose(up['left_hand'][:3, 3], SHOULDER + [0, ARM, 0], atol=1e-12)
    fwd = forward_kinematics(model, {'left_shoulder_pitch': np.pi / 2})
    assert_allclose(fwd['left_hand'][:3, 3], SHOULDER + [ARM, 0, 0], atol=1e-12)
    pts = avatar_frames.arm_points(model, np.zeros((1, len(model.joint_names))))
    assert_allclose(pts['left'][0, 3], SHOULDER + [0, 0, -ARM - 0.18], atol=1e-12)


def test_arm_sideways_drawn_at_its_fk_position_in_the_front_view(model):
    frame, lay = draw_one(model, pose(model, left_shoulder_roll=np.pi / 2))
    left, right = avatar_frames.COLOURS['left'], avatar_frames.COLOURS['right']
    for point in (SHOULDER + [0, ARM, 0], SHOULDER + [0, 0.29 + 0.13, 0],
                  SHOULDER + [0, ARM + 0.09, 0]):
        assert tuple(colour_at(frame, lay.project(0, 'front', point))) == left
    # the avatar's left is the image's right in the front view
    centre = lay.project(0, 'front', [0, 0, 0])
    assert lay.project(0, 'front', SHOULDER + [0, ARM, 0])[0] > centre[0]
    # where the hand hangs at rest there is no arm now; the right arm still hangs there
    hang = SHOULDER + [0, 0, -ARM]
    assert tuple(colour_at(frame, lay.project(0, 'front', hang))) == avatar_frames.COLOURS['panel']
    assert tuple(colour_at(frame, lay.project(0, 'front', hang * [1, -1, 1]))) == right


def test_arm_forward_drawn_in_the_side_view(model):
    frame, lay = draw_one(model, pose(model, left_shoulder_pitch=np.pi / 2,
                                      right_elbow=np.pi / 2))
    tip = SHOULDER + [ARM + 0.09, 0, 0]
    assert tuple(colour_at(frame, lay.project(0, 'side', tip))) == avatar_frames.COLOURS['left']
    # forward points right in the side view
    assert lay.project(0, 'side', tip)[0] > lay.project(0, 'side', [0, 0, 0])[0]
    # the right forearm, bent forward at the elbow, is horizontal at elbow height
    fore = np.array([0.13, -0.20, 0.44 - 0.29])
    assert tuple(colour_at(frame, lay.project(0, 'side', fore))) == avatar_frames.COLOURS['right']
    behind = np.array([-0.5, 0.0, 0.44])
    panel = avatar_frames.COLOURS['panel']
    assert tuple(colour_at(frame, lay.project(0, 'side', behind))) == panel


def ffprobe_streams(path) -> dict:
    """Return {codec_type: duration [s]} of the file's streams."""
    out = subprocess.run(['ffprobe', '-v', 'error', '-show_entries',
                          'stream=codec_type,duration', '-of', 'json', str(path)],
                         capture_output=True, text=True, check=True).stdout
    return {s['codec_type']: float(s['duration']) for s in json.loads(out)['streams']}


def decode_frame(path, index: int, size) -> np.ndarray:
    """Decode video frame number index of an MP4 to RGB [shape=(h, w, 3)]."""
    raw = subprocess.run(['ffmpeg', '-v', 'error', '-i', str(path), '-vf',
                          f'select=eq(n\\,{index})', '-frames:v', '1', '-f', 'rawvideo',
                          '-pix_fmt', 'rgb24', '-'], capture_output=True, check=True).stdout
    return np.frombuffer(raw, dtype=np.uint8).reshape(size[1], size[0], 3)


@pytest.mark.skipif(shutil.which('ffprobe') is None, reason='needs ffprobe')
def test_mp4_has_video_and_speech_as_long_as_the_audio_and_moves_on_time(model, tmp_path):
    duration, fps, size = 2.3, 30.0, (480, 360)
    roll = model.joint_names.index('left_shoulder_roll')
    q = np.zeros((4, len(model.joint_names)))
    q[2:, roll] = np.pi / 2  # the left arm jumps up sideways at t = 1 s
    traj = Trajectory(model.joint_names, [0.0, 0.999, 1.0, duration], q)
    out = render.render_video([('step', traj)], speech(duration), tmp_path / 'a.mp4',
                              urdf=URDF, fps=fps, size=size, progress=False)
    streams = ffprobe_streams(out)
    assert set(streams) == {'video', 'audio'}
    assert abs(streams['video'] - duration) <= 1 / fps + 1e-6
    assert abs(streams['audio'] - duration) <= 0.05
    lay = avatar_frames.Layout(size, 1)
    hand = lay.project(0, 'front', SHOULDER + [0, ARM - 0.05, 0])
    left = np.array(avatar_frames.COLOURS['left'])
    before, after = decode_frame(out, 15, size), decode_frame(out, 45, size)  # 0.5 s, 1.5 s
    assert np.abs(colour_at(after, hand) - left).max() < 40
    assert np.abs(colour_at(before, hand) - left).max() > 100


def test_ffmpeg_falls_back_to_the_imageio_wheel(monkeypatch):
    require('imageio_ffmpeg', 'pip install -e ".[render]"')
    monkeypatch.setattr(render.shutil, 'which', lambda name: None)
    exe = render.ffmpeg_exe()
    assert pathlib.Path(exe).is_file()
    assert 'ffmpeg' in subprocess.run([exe, '-version'], capture_output=True,
                                      text=True).stdout


def test_still_png_and_strip(model, tmp_path):
    from gesture_synth.audio.prosody import extract_frames
    y, sr = speech(3.0)
    tracks = [('a', pose(model, left_elbow=1.0)), ('b', pose(model, right_shoulder_roll=1.0))]
    out = render.render_still(tracks, (y, sr), tmp_path / 's.png', urdf=URDF, t_s=1.5,
                              size=(640, 300), class_track=[(0, 0, 60), (1, 60, 60)],
                              class_names=['beat', 'rest'], prosody=extract_frames(y, sr=sr))
    img = np.asarray(Image.open(out).convert('RGB'))
    assert img.shape == (300, 640, 3)
    # the cursor is in the middle of the strip (page of 3 s, t = 1.5 s): a black column
    x0, y0, x1, y1 = avatar_frames.Layout((640, 300), 2).strip_box()
    column = img[y0:y1, (x0 + x1) // 2 - 2:(x0 + x1) // 2 + 3]
    assert (column.sum(axis=2) == 0).any()
    # both class bands are drawn
    band = img[y0 + 3, :, :]
    for c in avatar_frames.CLASS_COLOURS[:2]:
        assert (band == c).all(axis=1).any()


def test_zeggs_motion_renders_every_frame(model, zeggs):
    from gesture_synth.audio.io import load_speech
    from gesture_synth.motion.bvh import read_bvh
    from gesture_synth.motion.arm import arm_motion
    from gesture_synth.robot.retarget import Retargeter
    retarget = Retargeter.from_yaml(REPO / 'config' / 'retarget.yaml', URDF)
    traj = retarget.apply(arm_motion(read_bvh(zeggs['bvh'])).to_trajectory())
    y, sr = load_speech(zeggs['wav'])
    frames = list(render.render_frames([('real', traj)], (y[:sr], sr), urdf=URDF,
                                       size=(320, 240)))
    assert len(frames) == 30
    left = np.array(avatar_frames.COLOURS['left'])
    counts = [(f == left).all(axis=2).sum() for f in frames]
    assert min(counts) > 20
    assert any(not np.array_equal(frames[0], f) for f in frames[1:])  # it moves


def test_bad_inputs_are_refused(model):
    bvh_named = Trajectory(['LeftArm_Zrotation'], [0.0], [[0.0]])
    with pytest.raises(ParameterError, match='retarget'):
        next(render.render_frames([('x', bvh_named)], speech(1.0), urdf=URDF))
    with pytest.raises(ParameterError, match='at least one'):
        next(render.render_frames([], speech(1.0), urdf=URDF))
    with pytest.raises(ParameterError, match='fps'):
        next(render.render_frames([('x', pose(model))], speech(1.0), urdf=URDF, fps=0))
    with pytest.raises(ParameterError, match='too small'):
        next(render.render_frames([('x', pose(model))], speech(1.0), urdf=URDF, size=(40, 40)))


def test_ffmpeg_failure_is_reported(model, tmp_path):
    with pytest.raises(render.GestureSynthError, match='ffmpeg failed'):
        render.render_video([('x', pose(model))], speech(1.0), tmp_path / 'no' / 'a.mp4',
                            urdf=URDF, size=(320, 240), progress=False)


def tiny_model(zeggs, folder: pathlib.Path) -> pathlib.Path:
    """Train a small model on the ZEGGS take (a few seconds) and return its path."""
    from gesture_synth.model.training import Recording, train, TrainingSettings
    settings = TrainingSettings(mode='unsupervised', prosody_branches=4, prosody_states=2,
                                gesture_branches=4, gesture_states=3, n_iter=3)
    model, _ = train([Recording(zeggs['wav'], zeggs['bvh'])], settings, progress=False)
    model.save(folder / 'tiny.npz')
    return folder / 'tiny.npz'


def speech_clip(zeggs, path: pathlib.Path, start_s: float, end_s: float) -> pathlib.Path:
    """Write a piece of the ZEGGS speech to path (at run time only) and return path."""
    import soundfile
    from gesture_synth.audio.io import load_speech
    y, sr = load_speech(zeggs['wav'])
    soundfile.write(path, y[int(start_s * sr):int(end_s * sr)], sr)
    return path


@pytest.mark.slow
def test_render_command_compares_real_hsmm_and_baseline(zeggs, tmp_path):
    from gesture_synth import cli
    model_path = tiny_model(zeggs, tmp_path)
    wav = speech_clip(zeggs, tmp_path / 'clip.wav', 5.0, 7.0)
    assert cli.main(['render', str(wav), '-m', str(model_path), '-o', str(tmp_path / 'c.mp4'),
                     '--compare', str(zeggs['bvh']), '--size', '960', '240',
                     '--still', str(tmp_path / 'c.png'), '--quiet']) == 0
    streams = ffprobe_streams(tmp_path / 'c.mp4')
    assert abs(streams['video'] - 2.0) <= 1 / 30 + 1e-6
    assert abs(streams['audio'] - 2.0) <= 0.05
    img = np.asarray(Image.open(tmp_path / 'c.png').convert('RGB'))
    assert img.shape == (240, 960, 3)
    for k in range(3):  # every column shows a left arm
        column = img[:, k * 320:(k + 1) * 320]
        assert (column == avatar_frames.COLOURS['left']).all(axis=2).sum() > 20


def test_performance_read_in_blocks_renders_as_the_whole_array(zeggs, tmp_path):
    """A speech file rendered block by block: the tracks, sound and frames of the array.

    performance_tracks plans with plan_file and hands the file on (not its samples): the
    same trajectories and plan as load_speech + Synthesizer.plan, the same 16-bit sound
    track, and the same frames, with the prosody plotted given or computed in blocks.
    """
    import soundfile
    from gesture_synth.audio.io import load_speech
    from gesture_synth.outputs.speech_source import FileSpeech
    from gesture_synth.robot.retarget import avatar_retargeter
    from gesture_synth.synthesis.synthesizer import Synthesizer
    wav = speech_clip(zeggs, tmp_path / 'clip.wav', 5.0, 8.0)
    y, sr = load_speech(wav)
    retargeter, urdf = avatar_retargeter(None, None)
    old_plan = Synthesizer.load(None).plan(y, sr)
    tracks, sound, plan, _, _ = performance.performance_tracks(wav)
    assert isinstance(sound, FileSpeech) and sound.n_samples == len(y)
    assert_allclose(plan.trajectory.positions, old_plan.trajectory.positions, rtol=0, atol=0)
    old = retargeter.apply(old_plan.trajectory)
    assert_allclose(tracks[0][1].positions, old.positions, rtol=0, atol=0)
    render._write_wav(str(tmp_path / 'a.wav'), render.speech_source((y, sr), dtype=np.float32))
    render._write_wav(str(tmp_path / 'f.wav'), sound)
    assert (tmp_path / 'a.wav').read_bytes() == (tmp_path / 'f.wav').read_bytes()
    assert_allclose(soundfile.read(str(tmp_path / 'f.wav'))[0], y, atol=1 / 32767)
    for prosody in (plan.frames, None):
        kw = dict(urdf=URDF, size=(320, 240), fps=10, prosody=prosody)
        new = render.render_frames(tracks, sound, **kw)
        for i, frame in enumerate(render.render_frames([('HSMM synthesis', old)], (y, sr), **kw)):
            assert np.array_equal(next(new), frame), i
            if i == 5:
                break


def test_windowed_clearance_retargets_as_the_whole(zeggs):
    """Hand clearance in windows of frames: the retargeted ZEGGS motion, bit for bit."""
    from gesture_synth.motion.arm import arm_motion
    from gesture_synth.motion.bvh import read_bvh
    from gesture_synth.robot.retarget import avatar_retargeter
    traj = arm_motion(read_bvh(zeggs['bvh'])).to_trajectory()
    whole = avatar_retargeter(None, None)[0]
    windowed = performance.windowed_clearance(avatar_retargeter(None, None)[0], frames=97)
    q = whole.apply(traj).positions
    assert np.array_equal(windowed.hand_clearance(q), whole.hand_clearance(q))
    assert np.array_equal(windowed.apply(traj).positions, whole.apply(traj).positions)
