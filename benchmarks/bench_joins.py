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

"""Benchmark: a recording's own phrases joined back at their recorded times, against it.

A model's pool holds the training motion cut into its gesture phrases. Appended in their
recorded order at their recorded times through the synthesis's trajectory builder (warp,
join, bounds: :meth:`Synthesizer.new_builder`), they should come out as the recording:
every join then joins two samples that were neighbours. The peer is the recording itself
(the pool's frames, phrase after phrase). Reported per model: the kinetic-energy peaks per
second (the evaluation's stroke rule, :func:`~gesture_synth.evaluation.stroke_offsets`'
detector without the speech mask), the share of joins whose first sample repeats the last
one (a held pose), the mean joint speed, and the distance from the recording (median and
99th percentile over samples and channels: the slew limit, the pool's 99th-percentile
step, holds back the fastest 1 % of the recording's steps, and the warp samples each
phrase half a frame late).
A join that held the last pose for a sample (the builder before this benchmark) gave the
ZEGGS take 7-10 % more peaks than it has.

Models: the shipped one, and any given with ``--model`` (e.g. one trained on the ZEGGS take:
``gesture-synth train z -o zeggs.npz``; nothing of the take is committed).
``--quick`` (CI smoke run): the shipped model only.

Usage: ``python benchmarks/bench_joins.py [--quick] [--model PATH ...]``.
"""

import argparse
import pathlib

import numpy as np

from gesture_synth.evaluation import follow, stroke_offsets
from gesture_synth.model.gesture_model import GestureModel
from gesture_synth.synthesis.synthesizer import Synthesizer


def ke_peaks_per_s(angles: np.ndarray, fps: float) -> float:
    """Kinetic-energy peaks per second: the evaluation's strokes, every frame counted."""
    every = np.ones(len(angles), dtype=bool)
    return len(stroke_offsets.stroke_times(angles, fps, every)) / (len(angles) / fps)


def rejoined(synth: Synthesizer) -> tuple:
    """Return (the pool's phrases joined at their recorded times, the joins' sample indices)."""
    pool = synth.model.pool
    builder, parts, joins, t = synth.new_builder(), [], [], 0.0
    for i in range(len(pool)):
        frames = pool.phrase(i)
        joins.append(builder.next_index)
        parts.append(builder.append(frames, t, len(frames) / pool.fps).positions)
        t += len(frames) / pool.fps
    return np.concatenate(parts), np.array(joins[1:])


def row(name: str, model: GestureModel) -> str:
    """One Markdown row of the table for one model."""
    synth = Synthesizer(model)
    pool = model.pool
    out, joins = rejoined(synth)
    ref = pool.frames[:len(out)]
    fps = pool.fps
    held = np.all(out[joins] == out[joins - 1], axis=1)
    moving = ~np.all(np.abs(ref[joins] - ref[joins - 1]) < 1e-9, axis=1)
    ours, peer = ke_peaks_per_s(out, fps), ke_peaks_per_s(ref, fps)
    gap = np.abs(out - ref)
    return (f'| {name} | {len(pool)} | {len(out) / fps:.1f} | {ours:.3f} | {peer:.3f} | '
            f'{ours / peer:.3f} | {np.mean(held[moving]) if moving.any() else 0.0:.2f} | '
            f'{follow.mean_joint_speed(out, fps=fps):.1f} / '
            f'{follow.mean_joint_speed(ref, fps=fps):.1f} | '
            f'{np.degrees(np.median(gap)):.2f} / {np.degrees(np.percentile(gap, 99)):.1f} |')


def run(quick: bool = False, models=()) -> str:
    """Return the benchmark's Markdown table (the shipped model, then each of ``models``)."""
    lines = ['| model | pool phrases | motion [s] | KE peaks / s, rejoined | KE peaks / s, '
             'recording (peer) | ratio | joins holding the pose | mean joint speed '
             'rejoined / recording [°/s] | distance to the recording, median / p99 [°] |',
             '|---|---|---|---|---|---|---|---|---|']
    lines.append(row('shipped', GestureModel.load(None)))
    for path in ([] if quick else models):
        lines.append(row(pathlib.Path(path).name, GestureModel.load(path)))
    return '\n'.join(lines)


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='CI smoke run (shipped model)')
    parser.add_argument('--model', action='append', default=[],
                        help='also a model file (repeatable)')
    args = parser.parse_args()
    print(run(args.quick, args.model))


if __name__ == '__main__':
    main()
