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

"""Labelled time spans (gesture phrases, prosodic units) as CSV or Praat TextGrid files.

A span is ``(label, start_s, end_s)`` in seconds. CSV files have the header
``label,start_s,end_s``; TextGrids are read from interval tiers of Praat's long ("text
file") and short formats, in UTF-8 or the UTF-16 that Praat writes for non-ASCII text.
"""

import csv
import os
import pathlib
import re
from typing import NamedTuple

import numpy as np

from gesture_synth.errors import ParameterError

CSV_HEADER = ('label', 'start_s', 'end_s')
_TOKEN = re.compile(r'"((?:[^"]|"")*)"|(<exists>|<absent>)|'
                    r'(?<![\w\[])([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)(?![\w\]])')


class Span(NamedTuple):
    """One labelled time span."""

    label: str
    start_s: float
    end_s: float


def validate_spans(spans, *, source: str = 'spans') -> list:
    """Return spans as a list of Span, checking finite times, start < end and time order."""
    out = []
    for i, s in enumerate(spans):
        try:
            label, start, end = s
            span = Span(str(label), float(start), float(end))
        except (TypeError, ValueError):
            raise ParameterError(f'{source}: item {i} {s!r} is not (label, start_s, end_s).') \
                from None
        if not (np.isfinite(span.start_s) and np.isfinite(span.end_s)
                and span.start_s < span.end_s):
            raise ParameterError(f'{source}: span {i} {span} must have finite start_s < end_s.')
        if out and span.start_s < out[-1].end_s - 1e-9:
            raise ParameterError(f'{source}: span {i} {span} starts before span {i - 1} ends '
                                 f'({out[-1].end_s} s); spans must be sorted, not overlapping.')
        out.append(span)
    return out


def read_labels(path, *, tier=None) -> list:
    """Read spans from a ``.csv`` or ``.TextGrid`` file (chosen by the file's suffix)."""
    suffix = pathlib.Path(path).suffix.lower()
    if suffix == '.csv':
        return read_labels_csv(path)
    if suffix == '.textgrid':
        return read_textgrid(path, tier=tier)
    raise ParameterError(f'{os.fspath(path)!r}: unknown label file type {suffix!r}; '
                         'expected .csv or .TextGrid.')


def read_labels_csv(path) -> list:
    """Read spans from a CSV file with the header ``label,start_s,end_s``."""
    src = os.fspath(path)
    try:
        with open(path, newline='', encoding='utf-8-sig') as f:
            rows = list(csv.reader(f))
    except OSError as err:
        raise ParameterError(f'Cannot read label file {src!r}: {err}.') from err
    if not rows or tuple(c.strip() for c in rows[0]) != CSV_HEADER:
        got = ','.join(rows[0]) if rows else ''
        raise ParameterError(f'{src}: the first line must be the header '
                             f'{",".join(CSV_HEADER)!r}, got {got!r}.')
    spans = []
    for n, row in enumerate(rows[1:], start=2):
        if not row or not ''.join(row).strip():
            continue
        if len(row) != 3:
            raise ParameterError(f'{src}, line {n}: {row!r} has {len(row)} fields, expected 3.')
        try:
            spans.append((row[0], float(row[1]), float(row[2])))
        except ValueError:
            raise ParameterError(f'{src}, line {n}: times {row[1]!r}, {row[2]!r} are not '
                                 'numbers (seconds).') from None
    return validate_spans(spans, source=src)


def write_labels_csv(path, spans) -> None:
    """Write spans to a CSV file with the header ``label,start_s,end_s`` (times to 1 µs)."""
    spans = validate_spans(spans)
    with open(path, 'w', newline='', encoding='utf-8') as f:
        w = csv.writer(f, lineterminator='\n')
        w.writerow(CSV_HEADER)
        for s in spans:
            w.writerow([s.label, f'{s.start_s:.6f}', f'{s.end_s:.6f}'])


def read_textgrid(path, *, tier=None, keep_empty: bool = False) -> list:
    """Read the spans of one interval tier of a Praat TextGrid (long or short format).

    Parameters
    ----------
    path : str or os.PathLike
        The TextGrid file.
    tier : str or None
        Name of the interval tier; None takes the first interval tier.
    keep_empty : bool
        Keep intervals whose text is empty (Praat's gaps); by default they are dropped.
    """
    src = os.fspath(path)
    try:
        raw = pathlib.Path(path).read_bytes()
    except OSError as err:
        raise ParameterError(f'Cannot read TextGrid {src!r}: {err}.') from err
    text = raw.decode('utf-16') if raw[:2] in (b'\xff\xfe', b'\xfe\xff') \
        else raw.decode('utf-8-sig', errors='replace')
    tiers = _parse_textgrid(text, src)
    intervals = {name: iv for cls, name, iv in tiers if cls == 'IntervalTier'}
    if not intervals:
        raise ParameterError(f'{src} has no interval tier.')
    if tier is None:
        tier = next(iter(intervals))
    if tier not in intervals:
        raise ParameterError(f'{src} has no interval tier {tier!r}; its interval tiers are '
                             f'{list(intervals)}.')
    spans = [s for s in intervals[tier] if keep_empty or s[0].strip()]
    return validate_spans(spans, source=f'{src} tier {tier!r}')


def _parse_textgrid(text: str, src: str) -> list:
    toks = []
    for m in _TOKEN.finditer(text):
        if m.group(1) is not None:
            toks.append(m.group(1).replace('""', '"'))
        elif m.group(2) is not None:
            toks.append(m.group(2))
        else:
            toks.append(float(m.group(3)))
    if toks[:2] != ['ooTextFile', 'TextGrid']:
        raise ParameterError(f'{src} is not a Praat TextGrid (no "ooTextFile"/"TextGrid" '
                             'header).')
    pos = 2

    def take(kind):
        nonlocal pos
        if pos >= len(toks):
            raise ParameterError(f'{src}: the TextGrid ends early (truncated?).')
        tok = toks[pos]
        pos += 1
        if not isinstance(tok, kind):
            raise ParameterError(f'{src}: expected a {"number" if kind is float else "string"}'
                                 f' at item {pos} of the TextGrid, got {tok!r}.')
        return tok

    take(float), take(float)
    if take(str) != '<exists>':
        return []
    tiers = []
    for _ in range(int(take(float))):
        cls, name = take(str), take(str)
        take(float), take(float)
        n = int(take(float))
        if cls == 'IntervalTier':
            items = [(lambda a, b: (take(str), a, b))(take(float), take(float))
                     for _ in range(n)]
        else:
            items = [(take(float), take(str)) for _ in range(n)]
        tiers.append((cls, name, items))
    return tiers


def write_textgrid(path, spans, *, tier: str = 'gestures', xmin: float = None,
                   xmax: float = None) -> None:
    """Write spans as one interval tier of a Praat TextGrid (long text format, UTF-8).

    Gaps between spans (and before/after them, to xmin/xmax) become empty intervals, as
    Praat requires the intervals of a tier to tile it.
    """
    spans = validate_spans(spans)
    lo = min([s.start_s for s in spans] + ([xmin] if xmin is not None else []) or [0.0])
    hi = max([s.end_s for s in spans] + ([xmax] if xmax is not None else []) or [1.0])
    ivs, t = [], lo
    for s in spans:
        if s.start_s > t + 1e-9:
            ivs.append(('', t, s.start_s))
        ivs.append((s.label, s.start_s, s.end_s))
        t = s.end_s
    if hi > t + 1e-9:
        ivs.append(('', t, hi))
    q = _quote
    lines = ['File type = "ooTextFile"', 'Object class = "TextGrid"', '',
             f'xmin = {lo!r}', f'xmax = {hi!r}', 'tiers? <exists>', 'size = 1', 'item []:',
             '    item [1]:', '        class = "IntervalTier"', f'        name = {q(tier)}',
             f'        xmin = {lo!r}', f'        xmax = {hi!r}',
             f'        intervals: size = {len(ivs)}']
    for i, (label, a, b) in enumerate(ivs, start=1):
        lines += [f'        intervals [{i}]:', f'            xmin = {float(a)!r}',
                  f'            xmax = {float(b)!r}', f'            text = {q(label)}']
    with open(path, 'w', encoding='utf-8', newline='\n') as f:
        f.write('\n'.join(lines) + '\n')


def _quote(s: str) -> str:
    return '"' + s.replace('"', '""') + '"'


def spans_to_frames(spans, class_names, *, n_frames: int, fps: float) -> np.ndarray:
    """Return the class index of each frame (-1 where no span covers it).

    Frame k (time k/fps) belongs to the span with ``start_s <= k/fps < end_s``; labels not
    in class_names raise ParameterError.

    Returns
    -------
    np.ndarray [shape=(n_frames,), int]
    """
    index = {c: i for i, c in enumerate(class_names)}
    out = np.full(int(n_frames), -1, dtype=int)
    t = np.arange(int(n_frames)) / fps
    for s in validate_spans(spans):
        if s.label not in index:
            raise ParameterError(f'Span label {s.label!r} is not one of {list(class_names)}.')
        out[(t >= s.start_s) & (t < s.end_s)] = index[s.label]
    return out
