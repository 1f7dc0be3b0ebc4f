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

"""The speech of queued utterances, cut into chunks that go out at their stamps.

What the say node publishes on ``audio``: each item's 16-bit PCM at the output rate, in
chunks of ``chunk`` samples, each stamped with the time its first sample plays on the
queue's clock (:class:`~gesture_synth.synthesis.utterances.Item`'s ``start_s`` plus its
offset). A chunk goes out once its stamp is due, never before, so a player that honours
stamps plays it with the motion; an item's audio stops at its ``audio_end_s`` (the end of
the speech or its cancel time). Kept out of the node so that it is tested without rclpy.
"""

from dataclasses import dataclass
from typing import Dict, List

import numpy as np

#: How far ahead of now a chunk's stamp may be and still count as due [s] (clock rounding).
DUE_TOLERANCE_S = 1e-4


@dataclass
class Chunk:
    """One audio message: its stamp [s, queue clock] and its samples (int16)."""

    stamp_s: float
    pcm: np.ndarray


class AudioPacer:
    """Each queued item's PCM and how much of it is out.

    Parameters
    ----------
    rate : int
        Output sample rate [Hz].
    chunk : int
        Samples per audio message.
    """

    def __init__(self, rate: int, chunk: int):
        self.rate, self.chunk = int(rate), max(1, int(chunk))
        self._pcm: Dict[int, np.ndarray] = {}
        self._sent: Dict[int, int] = {}

    def add(self, item_id: int, pcm: np.ndarray) -> None:
        """Hold an item's speech (int16 at ``rate``), none of it out yet."""
        self._pcm[item_id], self._sent[item_id] = pcm, 0

    def out_until_s(self, item) -> float:
        """When the audio already out of ``item`` stops playing [s, queue clock]."""
        return item.start_s + self._sent.get(item.id, 0) / self.rate

    def cancel_time(self, items, now_s: float, item_id: int = None) -> float:
        """Return when a cancel of ``item_id`` (None: all) takes effect [s].

        Now, or the end of the audio chunk already out if that is later: the sound then
        stops where the blend to rest begins.
        """
        out = [self.out_until_s(i) for i in items
               if (item_id is None or i.id == item_id) and i.start_s <= now_s]
        return max([now_s] + out)

    def due(self, items, now_s: float) -> List[Chunk]:
        """Return the chunks whose stamps are due at ``now_s``, in order; mark them out."""
        chunks = []
        for item in items:
            pcm = self._pcm.get(item.id)
            if pcm is None or item.dropped:
                continue
            end = min(len(pcm), int(round((item.audio_end_s - item.start_s) * self.rate)))
            while self._sent[item.id] < end:
                pos = self._sent[item.id]
                stamp = item.start_s + pos / self.rate
                if stamp > now_s + DUE_TOLERANCE_S:
                    break
                stop = min(pos + self.chunk, end)
                chunks.append(Chunk(stamp, pcm[pos:stop]))
                self._sent[item.id] = stop
        return chunks

    def forget(self, keep_ids) -> None:
        """Drop the speech of every item not in ``keep_ids`` (the queue pruned them)."""
        keep = set(keep_ids)
        for gone in [k for k in self._pcm if k not in keep]:
            self._pcm.pop(gone)
            self._sent.pop(gone)
