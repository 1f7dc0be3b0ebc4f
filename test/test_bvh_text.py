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

"""The MOTION text of a BVH file against Python's ``repr`` of every value (issue 22).

``format_frames`` prints each value by the kernel :mod:`gesture_synth.motion._repr_kernel`
(Ryu's shortest digits in integer arithmetic, laid out as ``float.__repr__`` lays them
out) in place of ``repr``; the text must stay byte for byte what ``repr`` printed. Here it
is held to ``repr`` itself on millions of random doubles of every magnitude and bit
pattern, on the edge cases of the algorithm and of the layout, to the formatter it
replaced (kept below as the reference), and on a synthesized take written to a file.
"""

import math
import struct

import numpy as np
import pytest

from gesture_synth.motion import _repr_kernel
from gesture_synth.motion.bvh import Bvh, format_bvh, format_frames, format_frames_bytes


def old_format_frames(frames: np.ndarray) -> str:
    """Return the text of the formatter that the kernel replaced (``repr``, one ``%``)."""
    frames = np.ascontiguousarray(frames, dtype=float)
    if len(frames) == 0:
        return ''
    bits = frames.view(np.uint64)
    fixed = np.all(bits == bits[:1], axis=0)
    line = ' '.join(repr(v) if k else '%r' for v, k in zip(frames[0].tolist(), fixed)) + '\n'
    if fixed.all():
        return line * len(frames)
    return (line * len(frames)) % tuple(frames[:, ~fixed].ravel().tolist())


def kernel_reprs(values) -> list:
    """Return the kernel's text of each value (one value a line), as a list of strings."""
    bits = np.ascontiguousarray(np.asarray(values, dtype=float).reshape(-1, 1)).view(np.uint64)
    out = np.empty(len(bits) * (_repr_kernel.MAX_REPR + 1), np.uint8)
    n = _repr_kernel.repr_lines(bits, np.frombuffer(b'\n', np.uint8),
                                np.array([0, 0, 1], np.int64), out, *_repr_kernel.tables())
    return out[:n].tobytes().decode('ascii').split('\n')[:-1]


def assert_reprs(values) -> None:
    values = np.asarray(values, dtype=float).ravel()
    got, want = kernel_reprs(values), list(map(repr, values.tolist()))
    assert len(got) == len(want)
    if got != want:
        bad = [(w, g) for w, g in zip(want, got) if w != g]
        raise AssertionError(f'{len(bad)} of {len(want)} differ from repr, e.g. '
                             f'(repr, kernel) {bad[:5]}')


def neighbours(values, ulps: int = 3) -> np.ndarray:
    """Return the values and the ``ulps`` floats either side of each (finite ones)."""
    bits = np.asarray(values, dtype=float).view(np.int64)
    steps = np.arange(-ulps, ulps + 1)
    out = (bits[:, None] + steps[None, :]).ravel().view(float)
    return out[np.isfinite(out)]


def test_tables_are_the_ryu_factors():
    inv, pos = _repr_kernel.tables()
    assert inv.shape == (342, 2) and pos.shape == (326, 2)
    for e in range(342):            # the kernel's ceil(log2 5^e), 1 for e = 0
        assert ((e * 1217359) >> 19) + 1 == max(1, (5 ** e).bit_length())
    for q in range(342):            # 2^(bits(5^q) - 1 + 122) / 5^q, rounded down, plus one
        word = int(inv[q, 0]) | int(inv[q, 1]) << 64
        assert word == 2 ** (max(1, (5 ** q).bit_length()) - 1 + 122) // 5 ** q + 1
    for i in range(326):            # 5^i to 121 bits, rounded down
        word = int(pos[i, 0]) | int(pos[i, 1]) << 64
        assert word.bit_length() == 121 and word == (5 ** i << 121) >> (5 ** i).bit_length()
    # two rows of Ryu's published small table (its factors of 5^-26 and 5^26)
    assert inv[26].tolist() == [7661987648932456967, 223007451985306231]
    assert pos[26].tolist() == [10376293541461622784, 93132257461547851]


@pytest.mark.slow
def test_random_bit_patterns_print_as_repr(rng):
    # every exponent alike: subnormals, huge, tiny, nan and inf patterns included
    assert_reprs(rng.integers(0, 2 ** 64, size=1_000_000, dtype=np.uint64).view(float))


@pytest.mark.slow
def test_random_values_of_every_magnitude_print_as_repr(rng):
    n = 400_000
    assert_reprs(rng.normal(size=n) * 10.0 ** rng.integers(-30, 31, size=n))
    assert_reprs(rng.uniform(-360.0, 360.0, size=n))                 # joint angles [deg]
    assert_reprs(np.round(rng.uniform(-200.0, 200.0, size=n), 4))    # offsets, reference pose
    scale = 10.0 ** rng.integers(0, 8, size=n)                     # 0 to 7 decimals
    assert_reprs(np.round(rng.normal(scale=30, size=n) * scale) / scale)
    assert_reprs(rng.uniform(-1, 1, size=n) * 2.0 ** rng.integers(-1074, 1024, size=n))
    assert_reprs(rng.integers(-2 ** 62, 2 ** 62, size=n).astype(float))


def test_edge_values_print_as_repr():
    specials = [0.0, -0.0, math.inf, -math.inf, math.nan, -math.nan,
                struct.unpack('<d', struct.pack('<Q', 0x7FF0000000000001))[0],
                struct.unpack('<d', struct.pack('<Q', 0xFFFFFFFFFFFFFFFF))[0],
                5e-324, -5e-324, 2.2250738585072014e-308, 2.2250738585072009e-308,
                1.7976931348623157e308, -1.7976931348623157e308, 90.0, -180.0, 95.0,
                1e-5, 1e-4, 1e16, 1e15, 9999999999999998.0, 1e22, 1e23, 0.1, 0.3, 2 / 3,
                1.5e-5, 0.5, 0.25, 4.35, 1e-310, 123456.789, 1e100, 2.0 ** 53, 2.0 ** 54]
    assert_reprs(specials)
    # every power of two (the asymmetric interval below it) and of ten, with neighbours
    assert_reprs(neighbours([2.0 ** e for e in range(-1074, 1024)]))
    assert_reprs(neighbours([float(f'1e{k}') for k in range(-323, 309)]))
    # where repr switches layout: 1e-4 and 1e16, and the integral values about them
    assert_reprs(neighbours([1e-4, 1e16, 1e-5, 1e15, 1e17, 0.001, 1.0, 10.0], ulps=50))
    assert_reprs(-neighbours([1e-4, 1e16], ulps=50))
    assert_reprs(np.arange(-100_000, 100_000, dtype=float))
    assert_reprs(np.arange(-4000, 4000) * 0.125)
    # the smallest subnormals and the largest ones
    assert_reprs(np.arange(0, 20_000, dtype=np.int64).view(float))
    assert_reprs((0x000FFFFFFFFFFFFF - np.arange(20_000, dtype=np.int64)).view(float))


def test_short_decimals_and_their_neighbours_print_as_repr(rng):
    # decimals of 1 to 17 digits at every exponent, read as floats, and the floats about them
    n = 60_000
    digits = rng.integers(1, 18, size=n)
    mantissa = [str(int(rng.integers(10 ** (d - 1), 10 ** d))) for d in digits.tolist()]
    exps = rng.integers(-340, 310, size=n).tolist()
    values = np.array([float(f'{m}e{e}') for m, e in zip(mantissa, exps)])
    assert_reprs(neighbours(values[np.isfinite(values) & (values != 0)], ulps=2))
    # few significant bits at every exponent: exact, short decimals (trailing-zero paths)
    small = np.arange(1, 256, 2, dtype=float)
    assert_reprs((small[:, None] * 2.0 ** np.arange(-1074, 970)[None, :]).ravel())


def test_exact_halves_round_to_the_even_digit():
    # integers N = D * 10^r + 5 * 10^(r-1) that are floats: the shortest decimal may drop the
    # digits from the 5 on, an exact tie between D and D + 1 that repr breaks to the even one
    rng = np.random.default_rng(22)
    ties = []
    for r in range(2, 24):
        half = 5 * 10 ** (r - 1)
        for e2 in range(1, r):
            lo, hi = 2 ** (52 + e2), 2 ** (53 + e2)
            first, last = -(-(lo - half) // 10 ** r), (hi - 1 - half) // 10 ** r
            if first > last:
                continue
            for d in rng.integers(first, last + 1, size=300).tolist():
                big = d * 10 ** r + half
                assert int(float(big)) == big
                ties.append(float(big))
    assert len(ties) > 10_000
    assert_reprs(neighbours(ties, ulps=1))
    assert_reprs(-np.array(ties))


@pytest.mark.parametrize('n, c', [(1, 1), (1, 5), (2, 42), (7, 3), (40, 12), (500, 42)])
def test_format_frames_equals_the_formatter_it_replaced(rng, n, c):
    frames = rng.normal(scale=50, size=(n, c))
    frames[:, 0] = 95.0                         # held channels, printed once
    if c > 2:
        frames[:, 2] = -0.0
        frames[n // 2:, 1] = 0.0                # 0.0 below -0.0: not one value
        frames[:n // 2, 1] = -0.0
    frames[rng.random((n, c)) < 0.1] = np.round(frames[0, -1], 2)
    if n > 1:
        frames[-1, -1] = 1e-300
        frames[0, -1] = 1.5e17
    if c > 4 and n > 1:
        frames[:, 3] = math.nan                 # held NaN, and NaN, inf among varying values
        frames[0, 4], frames[1, 4] = math.inf, -math.nan
    want = old_format_frames(frames)
    assert format_frames(frames) == want
    assert format_frames(np.asfortranarray(frames)) == want
    assert format_frames_bytes(frames) == want.encode('ascii')
    assert format_frames(frames[:, :1].repeat(3, axis=1)) == old_format_frames(
        frames[:, :1].repeat(3, axis=1))
    assert format_frames(np.zeros((0, c))) == ''
    assert format_frames(np.full((4, c), 0.5)) == old_format_frames(np.full((4, c), 0.5))


def test_a_synthesized_take_writes_the_old_bytes(tmp_path):
    from gesture_synth.motion.arm import apply_arm_motion
    from gesture_synth.motion.bvh import parse_bvh
    from gesture_synth.outputs.files import to_arm_motion, write_bvh_file, write_bvh_in_windows
    from gesture_synth.performance import synthesize_file
    from test_kernels import HELLO
    result = synthesize_file(HELLO)
    bvh = apply_arm_motion(parse_bvh(result.synthesizer.model.skeleton_bvh),
                           to_arm_motion(result))
    assert bvh.n_frames > 30 and (np.ptp(bvh.frames, axis=0) > 0).sum() >= 6
    old = format_bvh(Bvh(bvh.joints, bvh.frame_time, bvh.frames[:0]))
    old = old.replace('Frames: 0\n', f'Frames: {bvh.n_frames}\n') + old_format_frames(bvh.frames)
    old = old.encode('utf-8')
    assert write_bvh_file(result, tmp_path / 'take.bvh').read_bytes() == old
    for window in (1, 7, 4096):
        write_bvh_in_windows(bvh, tmp_path / f'take{window}.bvh', window=window)
        assert (tmp_path / f'take{window}.bvh').read_bytes() == old
    assert format_bvh(bvh).encode('utf-8') == old
