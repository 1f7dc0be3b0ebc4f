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

"""Read and write BVH motion capture of any skeleton (the input of §2.2).

A BVH file holds a joint hierarchy (names, offsets, per-joint channel lists) and a MOTION
block of one line of channel values per frame; rotations are in degrees, positions in the
file's length unit. :func:`read_bvh` parses the MOTION block with numpy in one pass, so a
several-megabyte take loads in a fraction of a second; :func:`write_bvh` prints it back so
that reading the written file gives the same values to the printed precision.
"""

from dataclasses import dataclass, field
import logging
import os
import re

import numpy as np

from gesture_synth.errors import MotionError
from gesture_synth.motion._repr_kernel import MAX_REPR, repr_lines, tables

logger = logging.getLogger(__name__)

_CHANNELS = frozenset({'Xposition', 'Yposition', 'Zposition',
                       'Xrotation', 'Yrotation', 'Zrotation'})


@dataclass
class BvhJoint:
    """One joint of a BVH hierarchy.

    Attributes
    ----------
    name : str
        Joint name as written in the file.
    parent : int
        Index of the parent joint in ``Bvh.joints`` (-1 for the root).
    offset : np.ndarray [shape=(3,)]
        Offset from the parent joint, in the file's length unit.
    channels : tuple of str
        The joint's channels in file order, e.g. ``('Zrotation', 'Yrotation', 'Xrotation')``.
    end_site : np.ndarray [shape=(3,)] or None
        Offset of the joint's End Site, if it has one.
    """

    name: str
    parent: int
    offset: np.ndarray
    channels: tuple
    end_site: np.ndarray = field(default=None)

    @property
    def rotation_order(self) -> str:
        """Axes of the rotation channels in file order, e.g. ``'ZYX'`` ('' if none)."""
        return ''.join(c[0] for c in self.channels if c.endswith('rotation'))


@dataclass
class Bvh:
    """A BVH take: hierarchy plus frames.

    Attributes
    ----------
    joints : list of BvhJoint
        Joints in file (depth-first) order; a parent always comes before its children.
    frame_time : float
        Seconds between frames.
    frames : np.ndarray [shape=(n_frames, n_channels), float]
        Channel values; rotations in degrees, columns in file order.
    """

    joints: list
    frame_time: float
    frames: np.ndarray

    def __post_init__(self):
        self.frames = np.asarray(self.frames, dtype=float)
        n = self.n_channels
        if self.frames.ndim != 2 or self.frames.shape[1] != n:
            raise MotionError(f'BVH frames have shape {self.frames.shape}, but the hierarchy '
                              f'has {n} channels: expected (n_frames, {n}).')
        if not (np.isfinite(self.frame_time) and self.frame_time > 0):
            raise MotionError(f'BVH frame time {self.frame_time!r} s is not positive; '
                              'expected e.g. 0.0333333 for 30 fps.')

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.frames.shape[0])

    @property
    def n_channels(self) -> int:
        """Total number of channels over all joints."""
        return sum(len(j.channels) for j in self.joints)

    @property
    def fps(self) -> float:
        """Frame rate [frames/s]."""
        return 1.0 / self.frame_time

    @property
    def joint_names(self) -> list:
        """Joint names in file order."""
        return [j.name for j in self.joints]

    def joint(self, name: str) -> BvhJoint:
        """Return the joint called name (MotionError listing the joints if there is none)."""
        for j in self.joints:
            if j.name == name:
                return j
        raise MotionError(f'The BVH has no joint {name!r}; its joints are: '
                          f'{", ".join(self.joint_names)}.')

    def channel_index(self, name: str) -> np.ndarray:
        """Return the frame columns of joint name's channels, in file order [shape=(n,)]."""
        start = 0
        for j in self.joints:
            if j.name == name:
                return np.arange(start, start + len(j.channels))
            start += len(j.channels)
        self.joint(name)  # raises with the list of joints
        raise AssertionError  # pragma: no cover

    def rotation_index(self, name: str) -> np.ndarray:
        """Return the frame columns of joint name's rotation channels, in file order."""
        cols = self.channel_index(name)
        chans = self.joint(name).channels
        return np.array([c for c, ch in zip(cols, chans) if ch.endswith('rotation')], dtype=int)


def read_bvh(path) -> Bvh:
    """Read a BVH file of any skeleton.

    Parameters
    ----------
    path : str or os.PathLike
        The BVH file.

    Returns
    -------
    Bvh
        Hierarchy, frame time and frames (degrees for rotations).

    Raises
    ------
    MotionError
        If the file cannot be read, is truncated, declares a different number of frames than
        it holds, or has non-numeric values.
    """
    try:
        with open(path, 'r', encoding='utf-8', errors='replace') as f:
            text = f.read()
    except OSError as err:
        raise MotionError(f'Cannot read BVH file {os.fspath(path)!r}: {err}.') from err
    return parse_bvh(text, source=os.fspath(path))


def parse_bvh(text: str, *, source: str = '<string>') -> Bvh:
    """Parse the text of a BVH file (see :func:`read_bvh`)."""
    m = re.search(r'^\s*MOTION\s*$', text, flags=re.MULTILINE)
    if not text.lstrip().startswith('HIERARCHY'):
        raise MotionError(f'{source} is not a BVH file: it does not start with HIERARCHY.')
    if m is None:
        raise MotionError(f'{source} is truncated: it has no MOTION block.')
    joints = _parse_hierarchy(text[:m.start()].split()[1:], source)
    frames, frame_time = _parse_motion(text[m.end():], sum(len(j.channels) for j in joints),
                                       source)
    return Bvh(joints, frame_time, frames)


def _parse_hierarchy(tokens: list, source: str) -> list:
    joints, stack, pos = [], [], 0

    def take(n=1):
        nonlocal pos
        if pos + n > len(tokens):
            raise MotionError(f'{source}: the HIERARCHY block ends early (truncated file?).')
        out = tokens[pos:pos + n]
        pos += n
        return out

    def floats(n):
        vals = take(n)
        try:
            return np.array([float(v) for v in vals])
        except ValueError:
            raise MotionError(f'{source}: non-numeric OFFSET {" ".join(vals)!r}.') from None

    while pos < len(tokens):
        tok = take()[0]
        if tok in ('ROOT', 'JOINT'):
            name = take()[0]
            if take()[0] != '{':
                raise MotionError(f'{source}: expected "{{" after joint {name!r}.')
            if take()[0] != 'OFFSET':
                raise MotionError(f'{source}: joint {name!r} has no OFFSET.')
            offset = floats(3)
            if take()[0] != 'CHANNELS':
                raise MotionError(f'{source}: joint {name!r} has no CHANNELS.')
            try:
                n = int(take()[0])
            except ValueError:
                raise MotionError(f'{source}: joint {name!r} has a bad channel count.') from None
            chans = tuple(take(n))
            bad = [c for c in chans if c not in _CHANNELS]
            if bad:
                raise MotionError(f'{source}: joint {name!r} has unknown channels {bad}; '
                                  f'expected some of {sorted(_CHANNELS)}.')
            joints.append(BvhJoint(name, stack[-1] if stack else -1, offset, chans))
            stack.append(len(joints) - 1)
        elif tok == 'End':
            if take()[0] != 'Site' or take()[0] != '{' or take()[0] != 'OFFSET' or not stack:
                raise MotionError(f'{source}: malformed End Site.')
            joints[stack[-1]].end_site = floats(3)
            if take()[0] != '}':
                raise MotionError(f'{source}: End Site of {joints[stack[-1]].name!r} '
                                  'is not closed.')
        elif tok == '}':
            if not stack:
                raise MotionError(f'{source}: unbalanced "}}" in the HIERARCHY.')
            stack.pop()
        else:
            raise MotionError(f'{source}: unexpected token {tok!r} in the HIERARCHY.')
    if stack:
        raise MotionError(f'{source}: the HIERARCHY block is not closed (truncated file?).')
    if not joints:
        raise MotionError(f'{source}: the HIERARCHY has no joints.')
    return joints


def _parse_motion(block: str, n_channels: int, source: str):
    lines = block.strip().split('\n')
    if len(lines) < 2:
        raise MotionError(f'{source}: the MOTION block has no "Frames:" and "Frame Time:".')
    m1 = re.fullmatch(r'\s*Frames:\s*(\d+)\s*', lines[0])
    m2 = re.fullmatch(r'\s*Frame Time:\s*(\S+)\s*', lines[1])
    if m1 is None or m2 is None:
        raise MotionError(f'{source}: expected "Frames: N" and "Frame Time: T" after MOTION, '
                          f'got {lines[0][:40]!r} and {lines[1][:40]!r}.')
    n_frames = int(m1.group(1))
    try:
        frame_time = float(m2.group(1))
    except ValueError:
        raise MotionError(f'{source}: bad frame time {m2.group(1)!r}.') from None
    rows = [ln for ln in lines[2:] if ln.strip()]
    if len(rows) != n_frames:
        what = 'truncated: it' if len(rows) < n_frames else 'inconsistent: it'
        raise MotionError(f'{source} is {what} declares {n_frames} frames but holds '
                          f'{len(rows)}.')
    body = ' '.join(rows).split()
    if len(body) != n_frames * n_channels:
        raise MotionError(f'{source}: {len(body)} values for {n_frames} frames of '
                          f'{n_channels} channels (expected {n_frames * n_channels}); '
                          'a line is short or long.')
    try:
        frames = np.array(body, dtype=float).reshape(n_frames, n_channels)
    except ValueError as err:
        raise MotionError(f'{source}: non-numeric value in the MOTION block ({err}).') from None
    if not np.all(np.isfinite(frames)):
        raise MotionError(f'{source}: the MOTION block holds NaN or infinite values.')
    return frames, frame_time


def format_bvh(bvh: Bvh, *, precision=None) -> str:
    """Return the BVH text of bvh.

    Parameters
    ----------
    bvh : Bvh
        The take to print.
    precision : int or None
        Decimals of every frame value; None prints each value in its shortest exact form
        (``repr``), so that reading the text back gives bit-identical frames.
    """
    out = ['HIERARCHY']
    children = {i: [] for i in range(len(bvh.joints))}
    roots = []
    for i, j in enumerate(bvh.joints):
        (children[j.parent] if j.parent >= 0 else roots).append(i)

    def emit(i, depth):
        j = bvh.joints[i]
        pad = '\t' * depth
        out.append(f'{pad}{"ROOT" if j.parent < 0 else "JOINT"} {j.name}')
        out.append(pad + '{')
        out.append(f'{pad}\tOFFSET {_fmt_vec(j.offset)}')
        out.append(f'{pad}\tCHANNELS {len(j.channels)} {" ".join(j.channels)}')
        for c in children[i]:
            emit(c, depth + 1)
        if j.end_site is not None:
            out.extend([f'{pad}\tEnd Site', pad + '\t{',
                        f'{pad}\t\tOFFSET {_fmt_vec(j.end_site)}', pad + '\t}'])
        out.append(pad + '}')

    for r in roots:
        emit(r, 0)
    out += ['MOTION', f'Frames: {bvh.n_frames}', f'Frame Time: {bvh.frame_time!r}']
    text = '\n'.join(out) + '\n'
    if bvh.n_frames:
        if precision is None:
            text += format_frames(bvh.frames)
        else:
            fmt = ' '.join([f'%.{int(precision)}f'] * bvh.n_channels)
            text += '\n'.join(fmt % tuple(r) for r in bvh.frames.tolist()) + '\n'
    return text


def format_frames(frames: np.ndarray) -> str:
    """Return the MOTION lines of ``frames`` [shape=(n, n_channels)]: ``repr`` of each value.

    The text is exactly one line per row, its values' ``repr`` joined by single spaces
    (shortest exact form, so that reading it back gives bit-identical frames); see
    :func:`format_frames_bytes`, whose ASCII text this is.
    """
    return format_frames_bytes(frames).decode('ascii')


def format_frames_bytes(frames: np.ndarray) -> bytes:
    """Return :func:`format_frames`'s text as ASCII bytes, as it is written to a file.

    A channel that holds one value in every row (on a model skeleton, every joint but the
    arms: 30 of 42 channels) is printed once, by ``repr``, into the literal text between
    the other values; those go through the kernel :func:`._repr_kernel.repr_lines`, which
    prints each value's ``repr`` (the same shortest digits, by Ryu's algorithm in integer
    arithmetic) into one byte buffer: 0.1 us a value against ``repr``'s 0.7 us, which took
    1.0 s of the offline hour's 9 s (issue 22). ``test/test_bvh_text.py`` holds the text to
    ``repr``'s on millions of values and on a synthesized take.
    """
    frames = np.ascontiguousarray(frames, dtype=float)
    if len(frames) == 0:
        return b''
    bits = frames.view(np.uint64)
    fixed = np.all(bits == bits[:1], axis=0)        # bitwise: 0.0 and -0.0 print apart
    pieces, text = [], ''
    for j, (v, k) in enumerate(zip(frames[0].tolist(), fixed)):
        text += ' ' if j else ''
        if k:
            text += repr(v)
        else:
            pieces.append(text)
            text = ''
    pieces.append(text + '\n')
    if fixed.all():
        return pieces[0].encode('ascii') * len(frames)
    literal = ''.join(pieces).encode('ascii')
    cuts = np.cumsum([0] + [len(p) for p in pieces], dtype=np.int64)
    values = np.ascontiguousarray(bits[:, ~fixed])
    out = np.empty(len(values) * (len(literal) + values.shape[1] * MAX_REPR), np.uint8)
    n = repr_lines(values, np.frombuffer(literal, np.uint8), cuts, out, *tables())
    return out[:n].tobytes()


def write_bvh(bvh: Bvh, path, *, precision=None) -> None:
    """Write bvh to path (see :func:`format_bvh`); rotations stay in degrees."""
    with open(path, 'w', encoding='utf-8', newline='\n') as f:
        f.write(format_bvh(bvh, precision=precision))


def _fmt_vec(v) -> str:
    return ' '.join(repr(float(x)) for x in v)
