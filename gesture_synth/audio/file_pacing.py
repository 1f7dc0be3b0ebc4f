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

"""A sound file played as timed chunks: which chunk goes out when, with which stamp (no ROS).

What audio_source publishes: the file's samples in chunks of ``chunk_s``, each stamped with
the wall time its first sample plays. The stamps are regular (each chunk's is the one before
plus its length, divided by ``rate_factor`` to play faster or slower); every chunk whose
stamp is due at an ask goes out then, so a late timer callback catches up instead of
stretching the sound. The first chunk, and the first after a stall of more than
:data:`RESYNC_S` (or a clock that jumped), is stamped now. At the end of the file it starts
again if asked to loop, else it has :attr:`FilePacer.ended`.
"""

from typing import List, Tuple

import numpy as np

#: A next stamp further than this from now [s] is not caught up with: it starts at now.
RESYNC_S = 0.5
#: How far ahead of now a chunk's stamp may be and still count as due [s] (clock rounding).
DUE_TOLERANCE_S = 1e-4


class FilePacer:
    """The chunks of one sound that are due, at regular stamps (see the module doc).

    Parameters
    ----------
    samples : np.ndarray [shape=(n_frames, n_channels)]
        The sound, any dtype.
    rate : int
        Its sample rate [Hz].
    chunk_s : float
        Length of a chunk [s] (at least one frame); may be changed between asks.
    rate_factor : float
        Playback speed (1: real time); may be changed between asks.
    """

    def __init__(self, samples: np.ndarray, rate: int, chunk_s: float,
                 rate_factor: float = 1.0):
        self.samples, self.rate = samples, int(rate)
        self.chunk_s, self.rate_factor = float(chunk_s), float(rate_factor)
        self.pos = 0                # next frame to send
        self.next_s = None          # stamp of the next chunk [s]; None: stamp it now
        self.ended = False          # the end was reached, not looping

    @property
    def chunk_frames(self) -> int:
        """Frames (per channel) in one chunk."""
        return max(1, int(round(self.chunk_s * self.rate)))

    @property
    def period_s(self) -> float:
        """Wall time one chunk lasts [s]: how often to ask."""
        return self.chunk_frames / self.rate / self.rate_factor

    def due(self, now_s: float, loop: bool = False) -> List[Tuple[float, np.ndarray]]:
        """Return the (stamp [s], frames) of the chunks due at ``now_s``, in order.

        At the end of the sound: start it again with ``loop``, else send nothing and set
        :attr:`ended`.
        """
        if self.pos >= len(self.samples):
            if not loop:
                self.ended = True
                return []
            self.pos = 0
        if self.next_s is None or abs(self.next_s - now_s) > RESYNC_S:
            self.next_s = now_s         # start (or resync after a stall) at the wall clock
        chunks = []
        while self.next_s <= now_s + DUE_TOLERANCE_S and self.pos < len(self.samples):
            chunk = self.samples[self.pos:self.pos + self.chunk_frames]
            chunks.append((self.next_s, chunk))
            self.pos += len(chunk)
            self.next_s += len(chunk) / self.rate / self.rate_factor
        return chunks
