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


"""Synthesize a speech file and write the motion as BVH, CSV or NPZ.

BVH goes on the model's own skeleton (stored in the model file) with the other joints
held at its reference pose; CSV and NPZ carry the raw joint angles in radians.
"""

from dataclasses import dataclass
import csv
import pathlib

import numpy as np

from gesture_synth.motion.bvh import Bvh, format_bvh, format_frames_bytes, parse_bvh
from gesture_synth.errors import ModelFileError
from gesture_synth.motion.arm import apply_arm_motion, ArmMotion
from gesture_synth.atomic import atomic_outputs
from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.outputs._csv_kernel import fixed_lines, MAX_FIXED


@dataclass
class SynthesisResult:
    """A synthesized performance and what it needs to be written out."""

    trajectory: Trajectory
    segments: list
    fps: float
    audio_s: float
    synthesizer: object          # the Synthesizer that made it (its model's skeleton, orders)


def to_arm_motion(result: SynthesisResult) -> ArmMotion:
    """Return the trajectory as an ArmMotion in the model's joints and channel orders."""
    orders = result.synthesizer.model.settings.get('channel_orders')
    if not orders:
        raise ModelFileError('The model does not record its joints\' channel orders; '
                             'retrain it with this version of gesture-synth.')
    return ArmMotion.from_trajectory(result.trajectory, orders, fps=result.fps)


def write_bvh_file(result: SynthesisResult, path) -> pathlib.Path:
    """Write the motion as BVH on the model's skeleton."""
    text = result.synthesizer.model.skeleton_bvh
    if not text:
        raise ModelFileError('The model has no skeleton to write BVH on; use --csv or --npz.')
    bvh = apply_arm_motion(parse_bvh(text, source='model skeleton'), to_arm_motion(result))
    write_bvh_in_windows(bvh, path)
    return pathlib.Path(path)


#: Frames formatted at once by write_bvh_in_windows (about 2 MB of text with 42 channels).
BVH_WINDOW_FRAMES = 4096


def write_bvh_in_windows(bvh: Bvh, path, *, window: int = BVH_WINDOW_FRAMES) -> None:
    """Write exactly :func:`~gesture_synth.motion.bvh.write_bvh`'s text, window by window.

    ``format_bvh`` builds the whole text at once: the frames as Python floats (32 B a
    value), their strings and the joined text, about 9x the frames' own float64 size
    (0.65 GB for 2 h at 30 fps on the 42-channel skeleton). Here the hierarchy is printed
    by format_bvh itself and the frame lines by its :func:`format_frames` (``repr`` of each
    value, shortest exact), ``window`` frames at a time, as the ASCII bytes that it makes
    (:func:`~gesture_synth.motion.bvh.format_frames_bytes`): the file is written in binary,
    the head encoded as UTF-8, which is what the text file of ``write_bvh`` holds (it
    translates no newline).
    """
    head = format_bvh(Bvh(bvh.joints, bvh.frame_time, bvh.frames[:0]))
    tail = f'Frames: 0\nFrame Time: {bvh.frame_time!r}\n'
    if not head.endswith(tail):
        raise ModelFileError('The BVH hierarchy does not print as expected; cannot write it.')
    head = head[:-len(tail)] + f'Frames: {bvh.n_frames}\nFrame Time: {bvh.frame_time!r}\n'
    with open(path, 'wb') as f:
        f.write(head.encode('utf-8'))
        for lo in range(0, bvh.n_frames, window):
            f.write(format_frames_bytes(bvh.frames[lo:lo + window]))


#: Rows of the CSV formatted at once by write_csv_file.
CSV_WINDOW_ROWS = 8192


def write_csv_file(traj: Trajectory, path, *, window: int = CSV_WINDOW_ROWS) -> pathlib.Path:
    """Write ``time_s, label, <joint angles in rad>`` rows.

    The header goes through ``csv.writer`` (it quotes a joint name that needs it); the
    numbers, which never need quoting, through :func:`format_csv_rows`, ``window`` rows
    at a time: the same text as a ``writerow`` per row.
    """
    with open(path, 'w', newline='') as fh:
        csv.writer(fh).writerow(['time_s', 'label'] + list(traj.joint_names))
        for lo in range(0, len(traj), window):
            part = slice(lo, lo + window)
            fh.write(format_csv_rows(np.column_stack([
                traj.times[part], traj.labels[part].astype(float), traj.positions[part]])))
    return pathlib.Path(path)


def format_csv_rows(rows: np.ndarray) -> str:
    """Return CSV lines of ``rows`` [shape=(n, 2 + n_joints)]: time, label, joint angles.

    With the CSV writer's formats (``%.4f`` time, ``%d`` label, ``%.6f`` angles), commas
    and CRLF: the text of a ``writerow`` per row. The kernel
    :func:`._csv_kernel.fixed_lines` prints it (the correctly rounded decimals in integer
    arithmetic: 0.35 → 0.07 s for the hour of speech), or, if a value is beyond its range
    (inf, nan, |x| from about 10^13 on), one ``%`` of the rows' whole template does.
    """
    rows = np.ascontiguousarray(rows, dtype=np.float64)     # %d prints a label exactly
    decimals = np.array([4, -1] + [6] * (rows.shape[1] - 2), dtype=np.int64)     # -1: %d
    out = np.empty(len(rows) * (rows.shape[1] * (MAX_FIXED + 1) + 2), np.uint8)
    n = fixed_lines(rows.view(np.uint64), decimals, _CRLF, out)
    if n >= 0:
        return out[:n].tobytes().decode('ascii')
    line = ','.join(['%.4f', '%d'] + ['%.6f'] * (rows.shape[1] - 2)) + '\r\n'
    return (line * len(rows)) % tuple(rows.ravel().tolist())


_CRLF = np.frombuffer(b'\r\n', dtype=np.uint8)


def write_npz_file(result: SynthesisResult, path) -> pathlib.Path:
    """Write times, angles, labels, joint names and the decoded segments (plain arrays)."""
    traj = result.trajectory
    with open(path, 'wb') as fh:   # a file object: np.savez would append .npz to a name
        np.savez(fh, times=traj.times, positions=traj.positions, labels=traj.labels,
                 joint_names=np.array(traj.joint_names),
                 segments=np.array(result.segments, dtype=np.int64).reshape(-1, 3))
    return pathlib.Path(path)


def write_all(result: SynthesisResult, *, bvh=None, csv=None, npz=None) -> list:
    """Write every requested output, all or none (see :mod:`.output_files`), return them."""
    with atomic_outputs(bvh, csv, npz) as (tmp_bvh, tmp_csv, tmp_npz):
        write_to(result, bvh=tmp_bvh, csv=tmp_csv, npz=tmp_npz)
    return [pathlib.Path(p) for p in (bvh, csv, npz) if p]


def write_to(result: SynthesisResult, *, bvh=None, csv=None, npz=None) -> None:
    """Write the requested outputs straight to these paths (temporaries of write_all)."""
    if bvh:
        write_bvh_file(result, bvh)
    if csv:
        write_csv_file(result.trajectory, csv)
    if npz:
        write_npz_file(result, npz)
