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

"""The CSV rows against Python's ``%`` formatting of every value (issue 22).

``write_csv_file`` prints its numbers by the kernel :mod:`gesture_synth.outputs._csv_kernel`
(``%.4f``, ``%d``, ``%.6f`` in integer arithmetic) in place of ``%``; the file must stay
byte for byte what ``%`` wrote. Here each format is held to ``%`` on random values of
every magnitude, on exact ties and on the edge cases, and the whole writer to the one it
replaced (kept below as the reference), the fallback to ``%`` included.
"""

import csv
import math

import numpy as np
import pytest

from gesture_synth.motion.trajectory import Trajectory
from gesture_synth.outputs import _csv_kernel
from gesture_synth.outputs.files import write_csv_file


def old_write_csv_file(traj, path, window=8192):
    """Write the CSV as write_csv_file wrote it before the kernel: one ``%`` per window."""
    line = ','.join(['%.4f', '%d'] + ['%.6f'] * len(traj.joint_names)) + '\r\n'
    with open(path, 'w', newline='') as fh:
        csv.writer(fh).writerow(['time_s', 'label'] + list(traj.joint_names))
        for lo in range(0, len(traj), window):
            part = slice(lo, lo + window)
            rows = np.column_stack([traj.times[part], traj.labels[part].astype(float),
                                    traj.positions[part]])
            fh.write((line * len(rows)) % tuple(rows.ravel().tolist()))


def kernel_texts(values, decimals: int):
    """Return the kernel's text of each value in one format, or None where it declines."""
    values = np.asarray(values, dtype=float).ravel()
    out = np.empty(_csv_kernel.MAX_FIXED + 2, np.uint8)
    texts = []
    for b in values.view(np.uint64).reshape(-1, 1):
        n = _csv_kernel.fixed_lines(b.reshape(1, 1), np.array([decimals], np.int64),
                                    np.frombuffer(b'\n', np.uint8), out)
        texts.append(out[:n - 1].tobytes().decode('ascii') if n >= 0 else None)
    return texts


def kernel_column(values, decimals: int):
    """Return the kernel's text of a column of values in one call (None if it declines)."""
    values = np.ascontiguousarray(np.asarray(values, dtype=float).reshape(-1, 1))
    out = np.empty(len(values) * (_csv_kernel.MAX_FIXED + 2), np.uint8)
    n = _csv_kernel.fixed_lines(values.view(np.uint64), np.array([decimals], np.int64),
                                np.frombuffer(b'\n', np.uint8), out)
    return None if n < 0 else out[:n].tobytes().decode('ascii').split('\n')[:-1]


def assert_formats(values, decimals=(4, 6, -1, 0, 1, 9)):
    values = np.asarray(values, dtype=float).ravel()
    for d in decimals:
        fmt = '%d' if d < 0 else f'%.{d}f'
        want = [fmt % v for v in values.tolist()]
        got = kernel_column(values, d)
        assert got is not None, f'{fmt}: the kernel declined a value of its range'
        if got != want:
            bad = [(w, g) for w, g in zip(want, got) if w != g]
            raise AssertionError(f'{fmt}: {len(bad)} of {len(want)} differ from %, e.g. '
                                 f'(%, kernel) {bad[:5]}')


@pytest.mark.slow
def test_random_values_of_every_magnitude_print_as_percent(rng):
    n = 200_000
    assert_formats(rng.normal(size=n) * 10.0 ** rng.integers(-12, 9, size=n))
    assert_formats(rng.uniform(-math.pi, math.pi, size=n))          # joint angles [rad]
    assert_formats(np.arange(n) / 30.0)                             # frame times [s]
    assert_formats(rng.uniform(-1, 1, size=n) * 2.0 ** rng.integers(-1074, 30, size=n))
    assert_formats(rng.integers(-2 ** 40, 2 ** 40, size=n).astype(float), decimals=(4, 6, -1))


def test_exact_halves_round_to_the_even_digit(rng):
    # j / 2^k has k binary digits after the point: at 4 decimals an exact half when k = 5,
    # at 6 when k = 7 (10^N = 2^N 5^N); with their neighbours
    j = rng.integers(-2 ** 20, 2 ** 20, size=1500)
    values = np.concatenate([j * 2.0 ** -k for k in range(1, 64)])
    values = np.concatenate([values, np.nextafter(values, np.inf), np.nextafter(values, -np.inf)])
    assert_formats(values)
    assert ('%.6f' % 0.0078125, '%.4f' % 0.03125) == ('0.007812', '0.0312')
    assert kernel_texts([0.0078125, 0.0234375], 6) == ['0.007812', '0.023438']


def test_edge_values_print_as_percent():
    edges = [0.0, -0.0, 1e-320, -1e-320, 5e-324, -5e-324, -4e-7, -5e-7, -6e-7, 4.9999995e-5,
             0.5, -0.5, 1.5, 2.5, -2.5, 0.99999995, 9.99995, -9.99995, 0.00005, 0.00015,
             123456789.123456789, 2.0 ** 30 + 0.5, -(2.0 ** 33) - 0.25]
    assert_formats(edges)
    # about the top of the range (|x| * 10^N < 2^64; %d: |x| < 2^63) and beyond it: the
    # kernel prints a value as % does, or declines one that it must (the caller uses %)
    big = [2.0 ** 52, 2.0 ** 53, 2.0 ** 60 + 2 ** 8, 2.0 ** 62, 2.0 ** 63 - 1024, 2.0 ** 63,
           2.0 ** 64, 1e300, 1.8446744073709e13, 1.8446744073710e13, 1.8446744073709e15,
           1.8446744073710e15, float(2 ** 64 // 10 ** 6), math.inf, -math.inf, math.nan]
    big += [-v for v in big]
    for d in (4, 6, -1, 0, 9):
        fmt = '%d' if d < 0 else f'%.{d}f'
        for value, got in zip(big, kernel_texts(big, d)):
            if got is None:
                assert not math.isfinite(value) or abs(value) * 10.0 ** max(d, 0) >= 9e18
            else:
                assert got == fmt % value


def _trajectory(rng, n, n_joints=12):
    times = np.arange(n) / 30.0
    positions = rng.normal(scale=0.8, size=(n, n_joints))
    labels = rng.integers(-1, 8, size=n)
    names = [f'Joint{k}_Zrotation' for k in range(n_joints - 1)] + ['a "quoted", one']
    return Trajectory(names, times, positions, labels)


@pytest.mark.parametrize('n, window', [(1, 8192), (500, 64), (3000, 8192)])
def test_write_csv_file_writes_the_old_bytes(tmp_path, rng, n, window):
    traj = _trajectory(rng, n)
    traj.positions[n // 2] = [-0.0, 0.0, 5e-7, -5e-7, 1e-300, -1e-300, 0.0078125, -0.0234375,
                              3.14159265, -2.5e-6, 1.5e-6, 7.0]
    write_csv_file(traj, tmp_path / 'new.csv', window=window)
    old_write_csv_file(traj, tmp_path / 'old.csv', window=window)
    assert (tmp_path / 'new.csv').read_bytes() == (tmp_path / 'old.csv').read_bytes()


def test_a_window_beyond_the_kernels_range_is_written_by_percent(tmp_path, rng):
    traj = _trajectory(rng, 300)
    traj.positions[10, 3], traj.positions[200, 0] = 1e20, -math.inf
    traj.positions[250, 1] = math.nan
    write_csv_file(traj, tmp_path / 'new.csv', window=64)
    old_write_csv_file(traj, tmp_path / 'old.csv', window=64)
    text = (tmp_path / 'new.csv').read_bytes()
    assert text == (tmp_path / 'old.csv').read_bytes()
    assert b'100000000000000000000.000000' in text and b'-inf' in text and b'nan' in text
