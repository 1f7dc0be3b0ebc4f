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
