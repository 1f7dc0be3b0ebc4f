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

"""The live timing's memory of a voice from one stream to the next (live.VoiceMemory)."""

import numpy as np
import pytest

from gesture_synth.audio.io import to_working_rate
from gesture_synth.audio.prosody import NormStats, ProsodyFrames
from gesture_synth.audio.speech_level import FrameLevels
from gesture_synth.audio.streaming import running_features, StreamingProsody
from gesture_synth.audio.tts import load_wav
from gesture_synth.timing import HOP_LENGTH

PRIOR = NormStats(mean=np.array([-8.0, np.log(140.0), 0.4]), std=np.array([4.0, 0.3, 0.3]))


def _stream(y: np.ndarray, **kwargs) -> tuple:
    """Push y in 25 ms chunks; return (stream, its frames, its normalised rows)."""
    sp = StreamingProsody(prior=PRIOR, **kwargs)
    frames, rows = [], []
    for k in range(0, len(y), HOP_LENGTH):
        f = sp.push(y[k:k + HOP_LENGTH])
        frames.append(f)
        rows.append(sp.features(f))
    rows.append(sp.flush_features())
    return sp, ProsodyFrames.concatenate(frames), np.concatenate(rows)


def test_a_stream_goes_on_with_the_normalisation_of_the_last(sentence_wav):
    speech = load_wav(sentence_wav)
    y = to_working_rate(speech.samples, speech.sample_rate)
    a, b = y[:len(y) // 2], 0.3 * y[len(y) // 2:]
    first, frames_a, _ = _stream(a)
    _, frames_b, rows_b = _stream(b, norm=first.norm)
    # one running normalisation over both streams' frames, offline
    both = running_features(ProsodyFrames.concatenate([frames_a, frames_b]), prior=PRIOR)
    np.testing.assert_allclose(rows_b[:, :3], both[len(frames_a):, :3], rtol=0, atol=1e-12)
    _, _, fresh = _stream(b)
    assert np.abs(fresh[:, 0] - rows_b[:, 0]).max() > 0.5    # the quieter half, seen as such


def test_a_stream_goes_on_with_the_level_reference_of_the_last(rng):
    rate = 80.0                                  # 2 envelope samples a frame
    a = np.exp(rng.normal(-3.0, 1.0, 401))       # 200 frames and one sample of a frame
    b = 0.1 * np.exp(rng.normal(-3.0, 1.0, 300))
    first = FrameLevels(rate)
    first.push(a)
    carried = FrameLevels.next_stream(first)
    got = np.concatenate([carried.push(b), carried.finish()])
    once = FrameLevels(rate)                     # the whole frames of a, then b
    want = np.concatenate([once.push(np.concatenate([a[:400], b])), once.finish()])[200:]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    fresh = FrameLevels(rate)
    alone = np.concatenate([fresh.push(b), fresh.finish()])
    assert np.median(got) < np.median(alone) - 10.0        # 20 dB down: quieter than the voice


def test_live_a_quieter_stream_moves_less_with_the_voice_remembered(sentence_wav):
    """After louder speech, the same sentence 12 dB down moves less than at full level.

    The known truth of speech_context, live; each stream fresh, it moves about as much.
    """
    from gesture_synth.synthesis.live import LiveSynthesizer
    from gesture_synth.synthesis.synthesizer import Synthesizer
    synth = Synthesizer.load()
    speech = load_wav(sentence_wav)
    y = to_working_rate(speech.samples, speech.sample_rate)

    def energy(x, voice):
        live = LiveSynthesizer(synth, voice=voice)
        parts = [live.push(x[k:k + HOP_LENGTH]) for k in range(0, len(x), HOP_LENGTH)]
        parts.append(live.flush())
        pos = np.concatenate([p.positions for p in parts if len(p)])
        return float(np.mean(np.sum((np.diff(pos, axis=0) * synth.fps) ** 2, axis=1))), \
            live.voice

    loud, voice = energy(y, None)
    quiet, voice = energy(0.25 * y, voice)
    again, _ = energy(y, voice)
    assert quiet < 0.7 * again
    fresh_quiet, _ = energy(0.25 * y, None)
    assert fresh_quiet == pytest.approx(loud, rel=0.3)
