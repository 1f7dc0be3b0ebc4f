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

"""See and hear a performance without a robot: the avatar drawn to MP4, with the speech.

Each track (a title and a :class:`Trajectory` in URDF joint names, radians) becomes one
column of the video with a front view and a side view of the avatar, posed by the URDF's
forward kinematics; under the columns run the current gesture class of each track and the
speech's pitch (F0) and intensity contours with a cursor at the current time. Several tracks
side by side give the paper's A/B setup (§6.5: real motion, HSMM synthesis, baseline).

Frames are drawn by :mod:`gesture_synth.outputs.drawing`, piped as raw RGB into ``ffmpeg``
(the system one, else the binary of the ``imageio-ffmpeg`` wheel) and muxed with the speech
as AAC; the video lasts exactly as long as the audio.
"""

import logging
import math
import os
import pathlib
import shutil
import subprocess
import tempfile
import warnings

import numpy as np
from PIL import Image

from gesture_synth.errors import GestureSynthError, ParameterError
from gesture_synth.outputs.drawing import arm_points, FrameRasterizer, joint_matrix
from gesture_synth.robot.kinematics import load_urdf
from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.outputs.speech_source import ArraySpeech, speech_source

logger = logging.getLogger(__name__)


def _prepare(tracks, audio, urdf, fps, size, prosody, class_track, class_names):
    """Validate the inputs and return (rasterizer, frame times, per-track points and labels)."""
    if not tracks:
        raise ParameterError('tracks is empty; give at least one (title, Trajectory).')
    if not (np.isfinite(fps) and 1 <= fps <= 120):
        raise ParameterError(f'fps={fps!r} must be in [1, 120], e.g. 30.')
    speech = speech_source(audio, dtype=np.float32)
    sr = speech.sr
    duration_s = speech.n_samples / float(sr)
    if size is None:
        size = (min(1920, 640 * len(tracks)), 480)
    size = tuple(int(s) - int(s) % 2 for s in size)
    if size[0] < 64 * len(tracks) or size[1] < 120:
        raise ParameterError(f'size={size} is too small for {len(tracks)} tracks; give at '
                             f'least ({64 * len(tracks)}, 120) pixels.')
    model = load_urdf(urdf)
    if prosody is None:
        prosody = _prosody(speech)
    raster = FrameRasterizer(model, [t for t, _ in tracks], size, duration_s,
                             prosody=prosody, class_track=class_track,
                             class_names=class_names)
    n_frames = max(1, int(math.ceil(duration_s * fps - 1e-6)))
    times = np.arange(n_frames) / fps
    points, labels = [], []
    for title, traj in tracks:
        if len(traj) > 1 and traj.duration_s < duration_s - 1.0:
            warnings.warn(f'Track {title!r} lasts {traj.duration_s:.2f} s but the speech '
                          f'{duration_s:.2f} s; its last pose is held.', stacklevel=3)
        points.append(arm_points(model, joint_matrix(model, traj, times)))
        idx = np.clip(np.searchsorted(traj.times, times, side='right') - 1, 0,
                      max(len(traj) - 1, 0))
        labels.append(traj.labels[idx] if len(traj) else np.full(n_frames, -1))
    return raster, times, points, np.stack(labels, axis=1), speech


def _prosody(speech):
    """Return the pitch and intensity frames of the speech (a file's block by block)."""
    if isinstance(speech, ArraySpeech):
        from gesture_synth.audio.prosody import extract_frames
        return extract_frames(speech.y, sr=speech.sr)
    from gesture_synth.audio.prosody import ProsodyFrames
    from gesture_synth.audio.streaming import StreamingProsody
    stream = StreamingProsody(sr=speech.sr)     # == extract_frames (decode_stream's use)
    return ProsodyFrames.concatenate([stream.push(b) for b in speech.chunks(1 << 20)])


def render_frames(tracks, audio, *, urdf, fps: float = 30.0, size=None, class_track=None,
                  prosody=None, class_names=None):
    """Yield the frames of a performance, one per 1/fps seconds of the audio.

    Parameters are those of :func:`render_video`.

    Yields
    ------
    np.ndarray [shape=(height, width, 3), uint8]
    """
    raster, times, points, labels, _ = _prepare(tracks, audio, urdf, fps, size, prosody,
                                                class_track, class_names)
    for i, t in enumerate(times):
        arms = [{side: p[side][i] for side in p} for p in points]
        yield raster.draw(float(t), arms, labels[i])


def render_still(tracks, audio, out_path, *, urdf, t_s: float = None, size=None,
                 class_track=None, prosody=None, class_names=None) -> pathlib.Path:
    """Write the frame at t_s (default: the middle of the speech) as a PNG and return its path."""
    raster, times, points, labels, speech = _prepare(tracks, audio, urdf, 30.0, size, prosody,
                                                     class_track, class_names)
    t = 0.5 * speech.n_samples / speech.sr if t_s is None else float(t_s)
    model = raster.model
    arms = [{side: p[side][0] for side in p}
            for p in (arm_points(model, joint_matrix(model, traj, np.array([t])))
                      for _, traj in tracks)]
    i = int(np.clip(np.searchsorted(times, t, side='right') - 1, 0, len(times) - 1))
    Image.fromarray(raster.draw(t, arms, labels[i])).save(out_path)
    return pathlib.Path(out_path)


def ffmpeg_exe() -> str:
    """Return the ffmpeg binary: the system's, else the one of the imageio-ffmpeg wheel."""
    exe = shutil.which('ffmpeg')
    if exe:
        return exe
    try:
        import imageio_ffmpeg
        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError) as exc:
        raise GestureSynthError('No ffmpeg found: install it (apt-get install ffmpeg) or '
                                '`pip install imageio-ffmpeg`.') from exc


def _video_codec(exe: str) -> list:
    out = subprocess.run([exe, '-hide_banner', '-encoders'], capture_output=True,
                         text=True).stdout
    if 'libx264' in out:
        return ['-c:v', 'libx264', '-preset', 'superfast', '-crf', '20', '-tune', 'animation']
    return ['-c:v', 'mpeg4', '-q:v', '3']


def render_video(tracks, audio, out_path, *, urdf, fps: float = 30.0, size=None,
                 class_track=None, prosody=None, class_names=None,
                 progress: bool = True) -> pathlib.Path:
    """Render a performance to MP4 (H.264 video, AAC speech), as long as the audio.

    Parameters
    ----------
    tracks : list of (str, Trajectory)
        Title and joint angles in URDF joint names [rad] of each column (e.g. real motion,
        HSMM synthesis, baseline: the A/B setup of §6.5). Missing joints are held at 0;
        a track shorter than the audio holds its last pose.
    audio : (np.ndarray, int), path or FileSpeech
        Mono speech samples [shape=(n,)] in [-1, 1] and their rate [Hz]; or a speech file
        (a path, or ``performance_tracks``' FileSpeech), read block by block at the
        working rate for the sound track: any length.
    out_path : str or os.PathLike
        MP4 file to write.
    urdf : str or KinematicModel
        The avatar (``urdf/avatar.urdf``).
    fps : float
        Video frame rate [frames/s].
    size : (int, int), optional
        Frame width and height [px] (even); default 640 px per track by 480.
    class_track : list of (class, start_frame, n_frames), optional
        Decoded gesture segments on the 25 ms grid (``Plan.segments``), drawn as bands.
    prosody : ProsodyFrames, optional
        Pitch and intensity to plot; computed from the audio when None.
    class_names : list of str, optional
        Names of the gesture classes (``synth.model.class_names``).
    progress : bool
        Show a tqdm progress bar over the frames.

    Returns
    -------
    pathlib.Path
        out_path.
    """
    from tqdm import tqdm
    raster, times, points, labels, speech = _prepare(tracks, audio, urdf, fps, size,
                                                     prosody, class_track, class_names)
    sr = speech.sr
    exe = ffmpeg_exe()
    w, h = raster.layout.size
    out_path = pathlib.Path(out_path)
    with tempfile.TemporaryDirectory() as tmp:
        wav = os.path.join(tmp, 'speech.wav')
        _write_wav(wav, speech)
        cmd = [exe, '-y', '-hide_banner', '-loglevel', 'error',
               '-f', 'rawvideo', '-pix_fmt', 'rgb24', '-s', f'{w}x{h}', '-r', f'{fps:g}',
               '-i', 'pipe:0', '-i', wav, '-map', '0:v:0', '-map', '1:a:0',
               *_video_codec(exe), '-pix_fmt', 'yuv420p',
               '-c:a', 'aac', '-b:a', '128k', '-ar', str(sr if sr >= 32000 else 48000),
               '-t', f'{speech.n_samples / sr:.6f}', '-movflags', '+faststart', str(out_path)]
        logger.info('rendering %d frames of %dx%d to %s', len(times), w, h, out_path)
        log_path = os.path.join(tmp, 'ffmpeg.log')
        with open(log_path, 'wb') as log, subprocess.Popen(
                cmd, stdin=subprocess.PIPE, stderr=log, bufsize=0) as proc:
            try:
                for i in tqdm(range(len(times)), unit='frame', disable=not progress,
                              desc='render'):
                    arms = [{side: p[side][i] for side in p} for p in points]
                    proc.stdin.write(raster.draw(float(times[i]), arms, labels[i]).tobytes())
                proc.stdin.close()
            except BrokenPipeError:
                pass  # ffmpeg stopped early: its log says why
            status = proc.wait()
        if status != 0:
            with open(log_path, encoding='utf-8', errors='replace') as f:
                err = f.read().strip()
            raise GestureSynthError(f'ffmpeg failed writing {out_path}: {err}')
    return out_path


def _write_wav(path: str, speech) -> None:
    """Write the speech as 16-bit PCM, a block at a time (the samples of one write)."""
    import soundfile
    with soundfile.SoundFile(path, 'w', speech.sr, 1, 'PCM_16') as f:
        for block in speech.chunks(1 << 20):
            f.write(np.clip(np.asarray(block, np.float32), -1.0, 1.0))


# -- a performance ----------------------------------------------------------------------
def baseline_motion(synth, duration_s: float, seed: int) -> Trajectory:
    """Return the paper's baseline (§6.1) for a Synthesizer's pool, as a Trajectory."""
    from gesture_synth.synthesis.baseline import baseline_trajectory
    out = baseline_trajectory(synth.model.pool, duration_s, fps=synth.fps,
                              rng=np.random.default_rng(seed), builder=synth.new_builder())
    return out[0] if isinstance(out, tuple) else out  # (trajectory, phrases) or trajectory


#: Frames of one hand-clearance check (forward kinematics of every link) at a time.
CLEARANCE_FRAMES = 4096


def windowed_clearance(retargeter, frames: int = CLEARANCE_FRAMES):
    """Return retargeter, its ``hand_clearance`` computed CLEARANCE_FRAMES frames at a time.

    The clearance is per frame (each frame's forward kinematics), so the values are the
    same; but ``apply``'s box avoidance asks it for every frame at once, and the poses of
    every link of 2 h at 30 fps alone took ~0.9 GB. (Belongs in robot.retarget itself.)
    """
    whole = type(retargeter).hand_clearance.__get__(retargeter)

    def hand_clearance(q):
        if len(q) <= frames:
            return whole(q)
        return np.concatenate([whole(q[lo:lo + frames]) for lo in range(0, len(q), frames)])
    retargeter.hand_clearance = hand_clearance
    return retargeter


def performance_tracks(audio, *, model=None, urdf=None, retarget=None, compare=None,
                       seed: int = 0) -> tuple:
    """Synthesize the tracks to show for a speech file.

    Parameters
    ----------
    audio : path
        The speech file.
    model, urdf, retarget : path, optional
        Model file, avatar URDF, retargeting YAML (default: the shipped ones).
    compare : path, optional
        A real motion BVH: also show it and the baseline (seeded with ``seed``), §6.5.

    Returns
    -------
    tracks : list of (str, Trajectory)
        In URDF joints: the HSMM synthesis, or real / HSMM / baseline with ``compare``.
    audio : FileSpeech
        The speech file, read block by block (``render_video`` and ``render_still`` take
        it as their audio): never held whole.
    plan : synthesizer.Plan
    class_names : list of str
    urdf : pathlib.Path
    """
    from gesture_synth.robot.retarget import avatar_retargeter
    from gesture_synth.synthesis.synthesizer import Synthesizer
    from gesture_synth.timing import WORKING_SR
    retargeter, urdf = avatar_retargeter(urdf, retarget)
    retargeter = windowed_clearance(retargeter)
    synth = Synthesizer.load(model)
    plan = synth.plan_file(audio)                  # read and analysed block by block
    n_samples = int(round(plan.audio_s * WORKING_SR))
    tracks = [('HSMM synthesis', retargeter.apply(plan.trajectory))]
    if compare:
        from gesture_synth.motion.bvh import read_bvh
        from gesture_synth.motion.arm import arm_motion
        real = arm_motion(read_bvh(compare)).to_trajectory()
        base = baseline_motion(synth, n_samples / WORKING_SR, seed)
        tracks = [('real motion', retargeter.apply(real)), tracks[0],
                  ('baseline', retargeter.apply(base))]
    sound = speech_source(audio, n_samples, dtype=np.float32)
    return tracks, sound, plan, list(synth.model.class_names), urdf


def render_performance(audio, video_path, *, still_path=None, still_time: float = None,
                       fps: float = 30.0, size=None, progress: bool = True,
                       **tracks) -> None:
    """Synthesize a speech file's motion and write it as an MP4 (and one frame as PNG).

    ``tracks`` are the keyword arguments of :func:`performance_tracks` (model, urdf,
    retarget, compare, seed); the rest are those of :func:`render_video` and
    :func:`render_still` (``still_time`` None: the middle).
    """
    shown, sound, plan, names, urdf = performance_tracks(audio, **tracks)
    common = dict(urdf=str(urdf), size=size, class_track=plan.segments,
                  prosody=plan.frames, class_names=names)
    render_video(shown, sound, video_path, fps=fps, progress=progress, **common)
    if still_path:
        render_still(shown, sound, still_path, t_s=still_time, **common)
