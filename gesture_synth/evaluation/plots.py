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


"""Pictures a person would rather look at than read: duration histograms (Fig. 5) and maps.

Matplotlib with the non-interactive Agg backend, so that plots work on a headless robot.
"""

import pathlib

import matplotlib
import numpy as np

from gesture_synth.atomic import atomic_outputs

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)


def duration_histograms(prosodic_unit_s, gesture_phrase_s, path, *, fps: float = 30.0,
                        title: str = 'Duration of prosodic units and gesture phrases'):
    """Plot the paper's Fig. 5: durations of prosodic units vs gesture phrases, in frames.

    Parameters
    ----------
    prosodic_unit_s, gesture_phrase_s : array-like [s]
        Durations of every prosodic unit and every gesture phrase.
    path : str or pathlib.Path
        Where to write the PNG.
    fps : float
        Frames per second of the x axis (the paper counts 30 fps frames).
    """
    units = np.asarray(prosodic_unit_s) * fps
    phrases = np.asarray(gesture_phrase_s) * fps
    top = max(np.percentile(np.concatenate([units, phrases]), 99), 10)
    bins = np.linspace(0, top, 40)
    fig, ax = plt.subplots(figsize=(7, 3.5), dpi=100)
    ax.hist(units, bins=bins, color='tab:blue', alpha=0.6, label='prosodic units')
    ax.hist(phrases, bins=bins, color='tab:red', alpha=0.6, label='gesture phrases')
    ax.set_xlabel(f'duration [frames at {fps:g} fps]')
    ax.set_ylabel('count')
    ax.set_title(title)
    ax.legend()
    return _save(fig, path)


def score_map(values: np.ndarray, alphas, betas, path, *, title: str, cmap: str = 'viridis'):
    """Plot a score over the (α, β) grid like the paper's Fig. 6 [values shape=(n_β, n_α)]."""
    fig, ax = plt.subplots(figsize=(4.5, 3.8), dpi=100)
    mesh = ax.pcolormesh(alphas, betas, values, cmap=cmap, shading='nearest')
    fig.colorbar(mesh, ax=ax)
    ax.set_xlabel('α (continuity vs duration)')
    ax.set_ylabel('β (motion vs rhythm)')
    ax.set_title(title)
    return _save(fig, path)


def bar_table(rows: dict, path, *, title: str):
    """Bar chart of named scores per method: ``rows = {metric: {method: value}}``."""
    metrics = list(rows)
    methods = list(next(iter(rows.values())))
    fig, axes = plt.subplots(1, len(metrics), figsize=(3 * len(metrics), 3.2), dpi=100)
    for ax, metric in zip(np.atleast_1d(axes), metrics):
        vals = [rows[metric][m] for m in methods]
        ax.bar(methods, vals, color=['tab:red', 'tab:gray', 'tab:green', 'tab:blue'][:len(vals)])
        ax.set_title(metric, fontsize=9)
        ax.tick_params(axis='x', labelrotation=30, labelsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def _save(fig, path) -> pathlib.Path:
    """Lay out, write (complete or not at all) and close a figure; return the path."""
    path = pathlib.Path(path)
    try:
        fig.tight_layout()
        with atomic_outputs(path) as (tmp,):
            fig.savefig(tmp, format=path.suffix.lstrip('.') or 'png')
    finally:
        plt.close(fig)
    return path
