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

"""The stream policies of the live nodes, without ROS: audio gaps and idle ends, label gaps."""

import numpy as np

from gesture_synth.synthesis.stream_policy import (AudioStreamPolicy, clean_samples, EnvelopeFeed,
                                                   FormatWait, LabelStreamPolicy, UtteranceAudio)

FMT = (16000, 1, 'S16LE')


def _open_audio(**kw) -> AudioStreamPolicy:
    policy = AudioStreamPolicy(kw.get('tol', 0.1), kw.get('new', 2.0), kw.get('idle', 0.25))
    policy.begin(100.0, FMT)
    policy.advance(320, now_s=10.0)              # 20 ms, ends at 100.02
    return policy


def test_a_short_stamp_gap_is_filled_with_silence():
    place = _open_audio().place(100.52, FMT)
    assert not place.new_stream and place.fill == 8000 and abs(place.gap_s - 0.5) < 1e-9


def test_jitter_within_the_tolerance_is_no_gap():
    assert _open_audio().place(100.05, FMT).fill == 0


def test_a_long_jump_either_way_or_a_new_format_starts_a_new_stream():
    policy = _open_audio()
    assert policy.place(103.0, FMT).new_stream
    assert policy.place(97.0, FMT).new_stream
    assert policy.place(100.02, (48000, 1, 'S16LE')).new_stream


def test_gaps_under_the_tolerance_add_up_until_they_are_filled():
    policy = _open_audio(tol=0.1)                       # samples end at 100.02
    fills, stamp = [], 100.02
    for _ in range(12):                                 # each chunk follows a lost one
        stamp += 0.02
        place = policy.place(stamp, FMT)
        fills.append(place.fill)
        policy.advance(place.fill + 320, now_s=10.0)
        stamp += 0.02
        assert abs(stamp - policy.prev_end_s) <= 0.1 + 1e-9   # never further behind
    assert sum(fills) > 0 and fills[:4] == [0, 0, 0, 0]
    assert abs(policy.prev_end_s - stamp) < 0.1


def test_stamp_jitter_that_does_not_add_up_fills_nothing():
    policy = _open_audio(tol=0.1)
    rng = np.random.default_rng(0)
    for k in range(1, 500):
        place = policy.place(100.0 + 0.02 * k + rng.uniform(0.0, 0.09), FMT)
        assert place.fill == 0 and not place.new_stream
        policy.advance(320, now_s=10.0)


def test_unstamped_audio_is_timed_by_its_samples():
    policy = _open_audio()
    assert policy.place(0.0, FMT).fill == 0
    policy.advance(16000, now_s=10.1)
    assert abs(policy.prev_end_s - 101.02) < 1e-9


def test_the_stream_ends_after_end_idle_s_without_audio():
    policy = _open_audio(idle=0.25)
    assert not policy.idle(10.2) and policy.idle(10.3)
    assert policy.end() == 100.0 and not policy.open and not policy.idle(20.0)


def test_non_finite_samples_are_a_dropout_and_loud_ones_clipped():
    x, n_bad, clipped = clean_samples(np.array([0.5, np.nan, np.inf, 1.5], np.float32))
    assert n_bad == 2 and clipped and list(x) == [0.5, 0.0, 0.0, 1.0]


def test_label_gaps_are_filled_and_long_ones_restart():
    policy = LabelStreamPolicy(max_gap_frames=10)
    step = policy.take(0, 5.0, [1, 2, 3])
    assert step.begin == 0 and not step.finish and list(step.labels) == [1, 2, 3]
    step = policy.take(5, 5.0, [4])                            # frames 3, 4 lost
    assert step.filled == 2 and list(step.labels) == [3, 3, 4] and step.begin is None
    step = policy.take(4, 5.0, [9, 9, 7])                      # frames 4, 5 repeated
    assert list(step.labels) == [7]
    step = policy.take(100, 5.0, [2])                          # too long to fill
    assert step.finish and step.begin == 100 and step.restart_gap == 93
    assert list(step.labels) == [2]


def test_a_new_stream_or_the_end_marker_commits_the_segment():
    policy = LabelStreamPolicy(max_gap_frames=10)
    policy.take(0, 5.0, [1])
    step = policy.take(0, 9.0, [2])
    assert step.finish and step.begin == 0
    step = policy.take(1, 9.0, [])
    assert step.finish and step.begin is None and not policy.open


def test_labels_after_an_idle_end_start_a_new_segment_where_they_are():
    policy = LabelStreamPolicy(max_gap_frames=400)
    policy.take(0, 5.0, [1] * 40)
    assert policy.close()
    step = policy.take(60, 5.0, [3, 3])
    assert not step.finish and step.begin == 60 and step.filled == 0


def test_the_envelope_feed_fills_gaps_and_drops_repeats():
    class Chunk:
        def __init__(self, first, n):
            self.first, self.samples = first, np.ones(n)
    feed = EnvelopeFeed(5.0, 0)
    assert feed.add(Chunk(0, 4)) == 0 and feed.add(Chunk(6, 2)) == 2
    assert list(feed.take()) == [1, 1, 1, 1, 0, 0, 1, 1]
    feed.add(Chunk(7, 3))                                      # 7 already handed out
    assert len(feed.take()) == 2 and feed.next == 10


def test_the_audio_info_subscription_asks_no_more_than_every_publisher_offers():
    from gesture_synth.synthesis.stream_policy import info_subscription
    assert info_subscription([]) is None
    assert info_subscription([(True, True)]) == (True, True)            # ours: latched
    assert info_subscription([(True, False)]) == (True, False)          # audio_capture-style
    assert info_subscription([(True, True), (True, False)]) == (True, False)
    assert info_subscription([(False, True), (True, True)]) == (False, True)


def test_the_first_chunks_wait_for_an_offered_format_for_a_while():
    wait = FormatWait(wait_s=0.75)
    assert wait.hold(10.0, known=False, offered=True)          # audio_info has a publisher
    assert wait.hold(10.5, known=False, offered=False)         # held since 10.0: still waits
    assert not wait.expired(10.7)
    assert wait.expired(10.75) and not wait.expired(11.0)      # runs out once
    assert not wait.hold(10.8, known=False, offered=True)      # and never holds again


def test_chunks_wait_for_no_format_once_it_is_known_or_without_a_publisher():
    known = FormatWait()
    assert not known.hold(0.0, known=True, offered=True)
    assert not known.hold(0.1, known=False, offered=True)      # a later format change
    assert not known.expired(5.0)
    unoffered = FormatWait()
    assert not unoffered.hold(0.0, known=False, offered=False)  # the parameters' format
    assert not unoffered.hold(0.1, known=False, offered=True)


def test_a_format_that_comes_ends_the_wait():
    wait = FormatWait(wait_s=0.75)
    assert wait.hold(0.0, known=False, offered=True)
    wait.end()                                                  # audio_info came
    assert not wait.expired(1.0)                                # nothing to warn about
    assert not wait.hold(1.1, known=False, offered=True)


def test_the_utterance_audio_is_held_whole_up_to_max_s():
    held = UtteranceAudio(max_s=1.0, rate=100)
    chunks = [np.full(30, k, np.float32) for k in range(4)]
    assert [held.append(c) for c in chunks] == [False, False, False, True]   # 120 >= 100
    np.testing.assert_array_equal(held.take(), np.concatenate(chunks))
    assert len(held.take()) == 0 and not held.append(chunks[0])              # forgotten
    held.clear()
    assert held.take().dtype == np.float32
