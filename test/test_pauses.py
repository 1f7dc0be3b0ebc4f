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

"""Pauses of the speech and the rest they put on the motion (known-answer signals)."""

import numpy as np
import pytest

from gesture_synth.errors import ParameterError
from gesture_synth.audio.speech_activity import (activity_threshold, envelope_levels,
                                                 pause_mask, percentiles)
from gesture_synth.model.training import pause_speed_ratio
from gesture_synth.synthesis.pauses import rest_gate, RestFilter, RestStage
from gesture_synth.motion.trajectory import Trajectory

RATE, FPS = 80.0, 30.0


def speech_envelope(rng, spans, duration_s):
    """Return an 80 Hz envelope: syllable-rate bursts in ``spans``, a faint floor elsewhere."""
    t = np.arange(int(duration_s * RATE)) / RATE
    env = 1e-4 * (1 + 0.1 * rng.random(len(t)))
    for a, b in spans:
        inside = (t >= a) & (t < b)
        env[inside] = 0.1 * (1.2 + np.sin(2 * np.pi * 4 * t[inside]))
    return env


def moving(n, rng):
    """Return a trajectory that moves all the time (a 1 Hz swing on 12 channels)."""
    t = np.arange(n) / FPS
    phase = rng.uniform(0, 2 * np.pi, 12)
    return Trajectory([f'j{i}' for i in range(12)], t,
                      0.5 * np.sin(2 * np.pi * t[:, None] + phase[None, :]))


def test_threshold_sits_between_floor_and_level():
    levels = np.concatenate([np.full(50, -9.0), np.full(50, -1.0)])
    thr = activity_threshold(levels)
    assert -9.0 < thr < -1.0
    # a 60 dB range: the threshold is 30 dB (3.45 nats of amplitude) below the level
    assert thr == pytest.approx(-1.0 - 30 * np.log(10) / 20)
    with pytest.raises(ParameterError, match='level'):
        activity_threshold([np.nan])


def test_pause_mask_keeps_only_long_silences():
    active = np.ones(100, dtype=bool)
    active[10:15] = False             # 5 samples = 0.17 s: a gap between words
    active[40:70] = False             # 1 s: a pause
    mask = pause_mask(active, hop_s=1 / FPS)
    assert not mask[10:15].any()
    assert mask[40:70].all() and mask.sum() == 30


def test_gate_ramps_down_after_and_up_before_a_pause():
    pause = np.zeros(90, dtype=bool)
    pause[30:60] = True
    t = np.arange(90) / FPS
    g = rest_gate(pause, t, hop_s=1 / FPS, ramp_s=0.2)
    assert np.all(g[:30] == 1) and np.all(g[60:] == 1)
    assert g[30] == pytest.approx(1.0) and g[45] == 0.0
    assert np.all(np.diff(g[30:37]) < 0) and np.all(np.diff(g[53:60]) > 0)


def test_filter_holds_in_a_pause_and_returns_to_the_plan(rng):
    traj = moving(150, rng)
    gate = np.ones(150)
    gate[50:80] = 0.0
    out = RestFilter(FPS, pause_gain=0.0).apply(traj.positions, gate)
    np.testing.assert_allclose(out[:50], traj.positions[:50])
    assert np.all(np.abs(np.diff(out[50:80], axis=0)) < 1e-12)          # held still
    np.testing.assert_allclose(out[-1], traj.positions[-1], atol=1e-3)  # caught up again


def test_a_pause_caps_the_speed_at_g0_times_the_speech_speed(rng):
    """In a pause the output moves at min(plan speed, g₀ × the plan's mean speech speed so far).

    A plan that already slows down in a pause is played as planned (the hold must not slow
    it a second time); one that keeps swinging is capped; before any speech it holds still.
    """
    steps = np.diff(moving(200, rng).positions, axis=0)
    steps[49:79] *= 0.1                       # the plan slows down in the first pause itself
    plan = np.concatenate([np.zeros((1, 12)), np.cumsum(steps, axis=0)])
    gate = np.ones(200)
    gate[:20] = gate[50:80] = gate[120:150] = 0.0
    out = RestFilter(FPS, pause_gain=0.5).apply(plan, gate)
    speed = np.linalg.norm(np.diff(out, axis=0), axis=1)
    planned = np.linalg.norm(steps, axis=1)
    speaking = gate[1:] >= 1.0
    cap = 0.5 * np.cumsum(planned * speaking) / np.maximum(np.cumsum(speaking), 1)
    assert speed[:19].max() < 1e-12                                   # no speech yet: held
    np.testing.assert_allclose(speed[49:79], planned[49:79], rtol=1e-9)   # already slow
    np.testing.assert_allclose(speed[119:149], np.minimum(planned, cap)[119:149], rtol=1e-9)
    assert np.all(planned[119:149] > cap[119:149])                    # the cap did bind


def test_stage_rests_in_the_pause_of_an_envelope(rng):
    env = speech_envelope(rng, [(0.0, 2.0), (3.0, 5.0)], 5.0)
    traj = moving(150, rng)
    stage = RestStage(FPS, RATE)
    stage.push_envelope(env)
    out = stage.apply(traj).positions
    speed = np.linalg.norm(np.diff(out, axis=0), axis=1)
    assert speed[66:84].max() < 1e-9                    # inside the pause, past the ramps
    assert speed[:55].min() > 0 and speed[100:].min() > 0


@pytest.mark.parametrize('chunk', [1, 7, 40])
def test_stage_streamed_in_chunks_equals_one_shot(rng, chunk):
    env = speech_envelope(rng, [(0.0, 2.0), (3.0, 5.5), (6.5, 8.0)], 8.0)
    traj = moving(240, rng)
    whole = RestStage(FPS, RATE)
    whole.push_envelope(env)
    expected = whole.apply(traj).positions
    live = RestStage(FPS, RATE)
    lead = int(RATE * 1.0)                  # the envelope runs a 1 s lag ahead of the motion
    live.push_envelope(env[:lead])
    parts, k = [], 0
    per_env = RATE / FPS
    while k < len(traj):
        n = min(chunk, len(traj) - k)
        live.push_envelope(env[lead + int(k * per_env):lead + int((k + n) * per_env)])
        piece = Trajectory(traj.joint_names, traj.times[k:k + n], traj.positions[k:k + n])
        parts.append(live.apply(piece).positions)
        k += n
    got = np.concatenate(parts)
    # the live speech level comes from the speech heard so far; once the first pause has
    # been heard the two agree sample for sample
    np.testing.assert_allclose(got[90:], expected[90:], atol=1e-9)


def test_speed_ratio_of_a_speaker_who_rests(rng):
    env = speech_envelope(rng, [(0.0, 2.0), (3.0, 5.0)], 5.0)
    traj = moving(150, rng).positions
    slow = traj.copy()
    t = np.arange(150) / FPS
    pause = (t >= 2.0) & (t < 3.0)
    slow[pause] = traj[pause][0] + 0.25 * (traj[pause] - traj[pause][0])
    ratio, pause_s = pause_speed_ratio(env, RATE, slow, FPS)
    assert pause_s == pytest.approx(1.0, abs=0.1)
    assert 0.15 < ratio < 0.4
    assert np.isnan(pause_speed_ratio(np.full(400, 0.1), RATE, traj, FPS)[0])


def test_levels_average_the_envelope_over_each_sample():
    env = np.repeat([1.0, np.e], 80)                 # 1 s at level 0, 1 s at level 1
    lv = envelope_levels(env, RATE, FPS, 0, 60)
    np.testing.assert_allclose(lv[:29], 0.0, atol=1e-12)
    np.testing.assert_allclose(lv[31:], 1.0, atol=1e-12)


def test_a_long_utterance_rests_in_its_late_pauses(rng):
    env = speech_envelope(rng, [(0.0, 35.0), (36.0, 40.0)], 40.0)
    traj = moving(1200, rng)
    stage = RestStage(FPS, RATE, keep_s=None)            # the utterance timing keeps it all
    stage.push_envelope(env)
    speed = np.linalg.norm(np.diff(stage.apply(traj).positions, axis=0), axis=1)
    assert speed[1056:1074].max() < 1e-9 and speed[:1040].min() > 0
    bounded = RestStage(FPS, RATE)                       # the live one forgets old speech
    bounded.push_envelope(env)
    with pytest.raises(ParameterError, match='older'):
        bounded.apply(traj)


def test_a_stream_that_opens_with_digital_silence_holds_still_through_it(rng):
    env = speech_envelope(rng, [(2.0, 4.0), (5.0, 6.0)], 6.0)
    env[:int(2.0 * RATE)] = 0.0                             # a TTS lead-in, a muted capture
    assert activity_threshold(envelope_levels(env[:80], RATE, FPS, 0, 30)) > -np.inf
    traj = moving(180, rng)
    live = RestStage(FPS, RATE)
    parts, lead = [], int(RATE * 1.0)                       # the envelope runs 1 s ahead
    live.push_envelope(env[:lead])
    for k in range(0, len(traj), 3):
        live.push_envelope(env[lead + int(k * RATE / FPS):lead + int((k + 3) * RATE / FPS)])
        parts.append(live.apply(Trajectory(traj.joint_names, traj.times[k:k + 3],
                                           traj.positions[k:k + 3])).positions)
    speed = np.linalg.norm(np.diff(np.concatenate(parts), axis=0), axis=1)
    assert speed[:int(1.8 * FPS)].max() < 1e-12             # silence: the arms wait
    assert speed[int(2.5 * FPS):int(3.8 * FPS)].min() > 0   # speech: they gesture


def reference_rest_gate(pause, times_s, *, hop_s, ramp_s=0.2, speech_starts=True):
    """Return rest_gate as it was before its kernel: every pause masks all the samples."""
    pause = np.asarray(pause, dtype=bool)
    t = np.asarray(times_s, dtype=float)
    g = np.ones(len(t))
    edges = np.diff(np.concatenate([[0], pause.astype(np.int8), [0]]))
    for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
        t0, t1 = a * hop_s, b * hop_s
        inside = (t >= t0) & (t < t1)
        down = (np.zeros(len(t)) if a == 0 and speech_starts
                else np.clip(1.0 - (t - t0) / ramp_s, 0.0, 1.0))
        up = np.clip(1.0 - (t1 - t) / ramp_s, 0.0, 1.0)
        g[inside] = np.minimum(g[inside], np.maximum(down, up)[inside])
    return g


class ReferenceRestFilter(RestFilter):
    """RestFilter with apply as it was before its kernel: a numpy loop over the samples."""

    def _factor(self, speed, gate):
        if gate >= 1.0:
            self.speech_sum += speed
            self.speech_sq += speed * speed
            self.speech_n += 1
        if self.pause_energy is None:
            cap = self.pause_gain * self.speech_sum / max(self.speech_n, 1)
            return 1.0 if speed <= cap else cap / speed
        if gate < 1.0:
            self.pause_sq += speed * speed
            self.pause_n += 1
        if self.pause_sq <= 0.0:
            return 1.0 if self.speech_n else 0.0
        wanted = self.pause_energy * self.speech_sq / max(self.speech_n, 1)
        return min(1.0, float(np.sqrt(wanted * self.pause_n / self.pause_sq)))

    def apply(self, planned, gate):
        x = np.asarray(planned, dtype=float)
        gate = np.asarray(gate, dtype=float)
        out = np.empty_like(x)
        for k in range(len(x)):
            if self.prev_out is None:
                y = x[k].copy()
            else:
                step = x[k] - self.prev_plan
                f = self._factor(float(np.sqrt(step @ step)), float(gate[k]))
                pred = self.prev_out + (f + (1.0 - f) * gate[k]) * step
                y = pred + (gate[k] >= 1.0) * self.c * (x[k] - pred)
            out[k] = y
            self.prev_plan, self.prev_out = x[k], y
        return out


def random_pauses(rng, n):
    """Return a random per-frame pause mask with runs of 1-30 frames."""
    runs = rng.integers(1, 30, n)
    return np.repeat(np.arange(n) % 2 == int(rng.integers(2)), runs)


@pytest.mark.parametrize('speech_starts', [True, False])
def test_rest_gate_is_bit_identical_to_the_masked_loop(rng, speech_starts):
    for _ in range(5):
        pause = random_pauses(rng, 20)
        t = np.sort(rng.uniform(-0.1, len(pause) / FPS + 0.1, 300))
        t[10:13] = t[10]                # repeated times
        for times in (t, rng.permutation(t)):
            np.testing.assert_array_equal(
                rest_gate(pause, times, hop_s=1 / FPS, ramp_s=0.15, speech_starts=speech_starts),
                reference_rest_gate(pause, times, hop_s=1 / FPS, ramp_s=0.15,
                                    speech_starts=speech_starts))


@pytest.mark.parametrize('kwargs', [{'pause_gain': 0.0}, {'pause_gain': 0.4},
                                    {'pause_energy': 0.2}, {'pause_energy': 0.0}])
def test_hold_kernel_is_bit_identical_to_the_numpy_loop(rng, kwargs):
    n = 240
    plan = np.cumsum(rng.normal(scale=0.05, size=(n, 12)), axis=0)
    plan[50:60] = plan[50]          # a held pose: zero steps
    gate = np.clip(rng.uniform(-0.5, 1.5, n), 0.0, 1.0)
    gate[:20] = 0.0                 # a pause before any speech
    new, ref = RestFilter(FPS, **kwargs), ReferenceRestFilter(FPS, **kwargs)
    got, want = [], []
    for lo, hi in ((0, 1), (1, 90), (90, 90), (90, 240)):      # chunk by chunk, as live
        got.append(new.apply(plan[lo:hi], gate[lo:hi]))
        want.append(ref.apply(plan[lo:hi], gate[lo:hi]))
    np.testing.assert_array_equal(np.concatenate(got), np.concatenate(want))
    assert (new.speech_n, new.pause_n) == (ref.speech_n, ref.pause_n)
    assert (new.speech_sum, new.speech_sq, new.pause_sq) == (ref.speech_sum, ref.speech_sq,
                                                             ref.pause_sq)


def test_percentiles_are_np_percentile_to_the_bit(rng):
    for n in (1, 2, 3, 19, 20, 21, 101, 937):
        for x in (rng.normal(size=n), np.round(rng.normal(size=n), 1)):     # ties too
            for q in ((5.0, 95.0), (0.0, 100.0), (25.0, 50.0)):
                want = tuple(float(v) for v in np.percentile(x, q))
                assert percentiles(x, *q) == want
                assert percentiles(x, q[1]) == want[1:]


def reference_pause_mask(active, *, hop_s, min_pause_s=0.4):
    """Return pause_mask as it was before it was vectorised: a loop over the silent runs."""
    active = np.asarray(active, dtype=bool)
    edges = np.diff(np.concatenate([[1], active.astype(np.int8), [1]]))
    out = np.zeros(len(active), dtype=bool)
    min_frames = int(np.ceil(min_pause_s / hop_s - 1e-9))
    for a, b in zip(np.flatnonzero(edges == -1), np.flatnonzero(edges == 1)):
        if b - a >= min_frames:
            out[a:b] = True
    return out


def test_pause_mask_is_the_run_loop(rng):
    for _ in range(20):
        active = ~random_pauses(rng, int(rng.integers(1, 40)))
        np.testing.assert_array_equal(pause_mask(active, hop_s=1 / FPS),
                                      reference_pause_mask(active, hop_s=1 / FPS))
    assert pause_mask(np.zeros(0, dtype=bool), hop_s=1 / FPS).shape == (0,)


@pytest.mark.parametrize('speech_starts', [True, False])
def test_stream_kernels_are_the_numpy_levels_mask_and_gate(rng, speech_starts):
    from gesture_synth.audio.speech_activity import log_envelope_levels, log_floored, MIN_PAUSE_S
    from gesture_synth.synthesis._rest_kernel import stream_gate, window_levels
    from gesture_synth.synthesis.pauses import RAMP_S
    held = 0
    for _ in range(20):
        runs = rng.integers(1, 80, int(rng.integers(1, 12)))       # speech and silences
        loud = np.repeat(np.arange(len(runs)) % 2 == int(rng.integers(2)), runs)
        env = np.abs(rng.normal(size=len(loud))) * np.where(loud, 1.0, 1e-4) * 10 ** rng.normal()
        log_env = log_floored(env)
        n = int(len(env) / RATE * FPS) + int(rng.integers(0, 5))    # samples past the end too
        levels = log_envelope_levels(log_env, RATE, FPS, 0, n)
        np.testing.assert_array_equal(window_levels(log_env, RATE, FPS, n), levels)
        thr = activity_threshold(levels[:max(1, n - 3)])
        times = rng.permutation(np.concatenate([np.arange(n), rng.uniform(0, n, 9)]) / FPS)
        want = rest_gate(pause_mask(levels > thr, hop_s=1 / FPS), times, hop_s=1 / FPS,
                         speech_starts=speech_starts)
        got = stream_gate(levels, thr, times, 1 / FPS, RAMP_S,
                          int(np.ceil(MIN_PAUSE_S * FPS - 1e-9)), speech_starts)
        np.testing.assert_array_equal(got, want)
        held += int(np.sum(want < 1))
    assert held > 0


@pytest.mark.parametrize('kwargs', [{'pause_gain': 0.4}, {'pause_energy': 0.2}])
def test_hold_filter_fed_a_sample_or_two_is_the_numpy_loop(rng, kwargs):
    """The live path's one- and two-sample pushes: steps from the last plan, to the bit."""
    n = 120
    plan = np.cumsum(rng.normal(scale=0.05, size=(n, 12)), axis=0)
    gate = np.clip(rng.uniform(-0.5, 1.5, n), 0.0, 1.0)
    new, ref = RestFilter(FPS, **kwargs), ReferenceRestFilter(FPS, **kwargs)
    edges = np.cumsum(rng.integers(1, 3, n))
    edges = np.concatenate([[0], edges[edges < n], [n]])
    for lo, hi in zip(edges[:-1], edges[1:]):
        np.testing.assert_array_equal(new.apply(plan[lo:hi], gate[lo:hi]),
                                      ref.apply(plan[lo:hi], gate[lo:hi]))
    assert (new.speech_n, new.pause_n) == (ref.speech_n, ref.pause_n)
    assert (new.speech_sum, new.speech_sq, new.pause_sq) == (ref.speech_sum, ref.speech_sq,
                                                             ref.pause_sq)
    assert isinstance(new.speech_sum, float) and isinstance(new.speech_n, int)


def test_scalar_rounding_and_threshold_forms_are_numpys(rng):
    """math.floor/ceil where np.floor/ceil were taken of one float; the threshold's constant."""
    import math
    from gesture_synth.audio.speech_activity import (activity_threshold, percentiles,
                                                     SILENCE_LEVEL, SPEECH_PERCENTILE,
                                                     SPEECH_RANGE_DB)
    xs = np.concatenate([rng.uniform(-1e4, 1e4, 2000), np.arange(-50, 50) / 3.0,
                         np.arange(0, 3000) / 80.0 * 30.0 - 1e-9, [0.0, -0.0, 1e-12]])
    for x in xs.tolist():
        assert math.ceil(x) == int(np.ceil(x)) and math.floor(x) == int(np.floor(x))
    for _ in range(50):
        levels = rng.normal(-6, 2, int(rng.integers(1, 900)))
        lo, hi = percentiles(levels, 100.0 - SPEECH_PERCENTILE, SPEECH_PERCENTILE)
        want = (SILENCE_LEVEL + 1e-6 if hi - lo < 1e-6 else
                float(max(0.5 * (lo + hi), hi - SPEECH_RANGE_DB * np.log(10.0) / 20.0)))
        assert activity_threshold(levels) == want
