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

"""Tests of labelled spans in CSV and Praat TextGrid files."""

import numpy as np
from numpy.testing import assert_array_equal
import pytest

from gesture_synth.errors import ParameterError
from gesture_synth.motion.labels_io import (Span, read_labels, read_labels_csv, read_textgrid,
                                            spans_to_frames, write_labels_csv, write_textgrid)

SPANS = [Span('rest', 0.0, 1.5), Span('left', 1.5, 3.275), Span('say "hi", ok', 3.275, 4.0)]

SHORT = '''File type = "ooTextFile"
Object class = "TextGrid"

0
3
<exists>
2
"TextTier"
"points"
0
3
1
1.5
"p 1"
"IntervalTier"
"words"
0
3
3
0
1.25
"hello"
1.25
2
""
2
3
"world 2"
'''

LONG_PRAAT = '''File type = "ooTextFile"
Object class = "TextGrid"

xmin = 0
xmax = 2.5
tiers? <exists>
size = 2
item []:
    item [1]:
        class = "IntervalTier"
        name = "phones"
        xmin = 0
        xmax = 2.5
        intervals: size = 1
        intervals [1]:
            xmin = 0
            xmax = 2.5
            text = "a"
    item [2]:
        class = "IntervalTier"
        name = "gestures"
        xmin = 0
        xmax = 2.5
        intervals: size = 2
        intervals [1]:
            xmin = 0
            xmax = 1.2
            text = "rest"
        intervals [2]:
            xmin = 1.2
            xmax = 2.5
            text = "symmetric"
'''


def test_csv_round_trip(tmp_path):
    write_labels_csv(tmp_path / 'a.csv', SPANS)
    assert (tmp_path / 'a.csv').read_text().splitlines()[0] == 'label,start_s,end_s'
    assert read_labels_csv(tmp_path / 'a.csv') == SPANS
    assert read_labels(tmp_path / 'a.csv') == SPANS


def test_textgrid_round_trip(tmp_path):
    path = tmp_path / 'a.TextGrid'
    write_textgrid(path, SPANS[:2] + [Span('x', 3.5, 4.0)], tier='g', xmax=5.0)
    assert read_textgrid(path, tier='g') == SPANS[:2] + [Span('x', 3.5, 4.0)]
    full = read_textgrid(path, keep_empty=True)
    assert [s.label for s in full] == ['rest', 'left', '', 'x', '']
    assert full[-1].end_s == 5.0
    write_textgrid(path, SPANS)
    assert read_labels(path) == SPANS


def test_textgrid_short_format_and_tier_choice(tmp_path):
    path = tmp_path / 's.TextGrid'
    path.write_text(SHORT)
    assert read_textgrid(path) == [Span('hello', 0.0, 1.25), Span('world 2', 2.0, 3.0)]
    with pytest.raises(ParameterError, match=r"no interval tier 'points'.*\['words'\]"):
        read_textgrid(path, tier='points')


def test_textgrid_long_praat_utf16(tmp_path):
    path = tmp_path / 'l.TextGrid'
    path.write_bytes(LONG_PRAAT.encode('utf-16'))
    assert read_textgrid(path, tier='gestures') == [Span('rest', 0.0, 1.2),
                                                    Span('symmetric', 1.2, 2.5)]
    assert read_textgrid(path) == [Span('a', 0.0, 2.5)]


@pytest.mark.parametrize('text, match', [
    ('lab,start,end\nrest,0,1\n', 'header'),
    ('label,start_s,end_s\nrest,0,x\n', 'line 2.*not numbers'),
    ('label,start_s,end_s\nrest,0\n', 'line 2.*2 fields'),
    ('label,start_s,end_s\nrest,1,0.5\n', 'start_s < end_s'),
    ('label,start_s,end_s\nrest,0,1\nleft,0.5,2\n', 'starts before span 0 ends'),
])
def test_csv_errors(tmp_path, text, match):
    (tmp_path / 'b.csv').write_text(text)
    with pytest.raises(ParameterError, match=match):
        read_labels_csv(tmp_path / 'b.csv')


def test_other_errors(tmp_path):
    (tmp_path / 'x.TextGrid').write_text('hello')
    with pytest.raises(ParameterError, match='not a Praat TextGrid'):
        read_textgrid(tmp_path / 'x.TextGrid')
    (tmp_path / 't.TextGrid').write_text(SHORT[:SHORT.index('"hello"')])
    with pytest.raises(ParameterError, match='ends early'):
        read_textgrid(tmp_path / 't.TextGrid')
    with pytest.raises(ParameterError, match="unknown label file type '.txt'"):
        read_labels(tmp_path / 'a.txt')
    with pytest.raises(ParameterError, match='Cannot read'):
        read_labels_csv(tmp_path / 'missing.csv')


def test_spans_to_frames():
    frames = spans_to_frames([('b', 0.0, 0.1), ('a', 0.2, 0.3)], ['a', 'b'], n_frames=12,
                             fps=30.0)
    expected = np.array([1, 1, 1, -1, -1, -1, 0, 0, 0, -1, -1, -1])
    assert_array_equal(frames, expected)
    with pytest.raises(ParameterError, match="'c' is not one of"):
        spans_to_frames([('c', 0, 1)], ['a'], n_frames=3, fps=30.0)
