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

"""A PortAudio output stream (sounddevice) that plays a :class:`PlayoutQueue` on time.

The stream runs from :class:`Speaker`'s start to its close, writing silence when nothing is
due: opening a PulseAudio stream here stalled its callbacks 1.4 s after the first five, so
it is opened once, not per utterance. Each callback gives the block's DAC time to the
:class:`~gesture_synth.audio.dac_clock.DacClock`, then renders the queue into the block.
Mono float32 at the rate of the audio (the sound server resamples). The optional
``speaker`` extra (sounddevice, and PortAudio: ``apt-get install libportaudio2``). No ROS.
"""

import logging
import time

from gesture_synth.audio.dac_clock import DacClock
from gesture_synth.audio.playout import PlayoutQueue
from gesture_synth.errors import ParameterError

logger = logging.getLogger(__name__)

#: Output buffer asked of PortAudio [s]: the DAC clock places the chunks whatever it is, so a
#: deep buffer costs only playout delay, and rides out a starved callback: PortAudio's
#: 'high' default (35 ms here) underran again and again at a load average of 25 on 2 cores.
LATENCY_S = 0.1
#: The stream plays once its clock has held this long [s] ...
STABLE_S = 0.1
#: ... which it must within this [s] of opening (PulseAudio here: 1.4 s).
START_BOUND_S = 5.0


def check_latency(output_latency_s: float, playout_delay_s: float) -> None:
    """Raise ParameterError unless the output buffer is shorter than the playout delay [s]."""
    if output_latency_s >= playout_delay_s:
        raise ParameterError(f'output_latency_s={output_latency_s:g} must be under '
                             f'playout_delay_s={playout_delay_s:g}: every chunk would come '
                             'too late to be heard on time.')


class NoOutput(RuntimeError):
    """No sound can be played here (no sounddevice, no PortAudio, no output device)."""


class Speaker:
    """Open ``device`` ('' = default) at ``rate`` Hz and play ``self.queue`` on time.

    ``now_s()`` is the wall clock the chunks' times are on (read in every callback);
    ``latency_s`` the buffer asked of PortAudio (the device may round it).
    Raises :class:`NoOutput` with what to do when nothing can be opened.
    """

    def __init__(self, device: str, rate: int, now_s, latency_s: float = LATENCY_S):
        try:
            import sounddevice
        except (ImportError, OSError) as exc:
            raise NoOutput(f'no sound: sounddevice and PortAudio are needed ({exc}); pip '
                           'install "gesture_synth[speaker]" and apt-get install '
                           'libportaudio2') from exc
        self.clock = DacClock(rate)
        self.queue = PlayoutQueue(self.clock)
        self.underflows = 0
        self.errors = 0
        self.reported_latency_s = 0.0     # until the stream is open
        self._now_s = now_s
        self._frame = 0
        try:
            self._stream = sounddevice.OutputStream(
                device=device or None, samplerate=rate, channels=1, dtype='float32',
                latency=float(latency_s), callback=self._callback)
            self._stream.start()
        except (sounddevice.PortAudioError, ValueError) as exc:
            raise NoOutput(f'no audio output device could be opened ({exc}): connect one, '
                           'or choose one with device:=NAME (python -m sounddevice lists '
                           'them)') from exc
        info = sounddevice.query_devices(self._stream.device)
        self.name = str(info['name'])
        self.reported_latency_s = float(self._stream.latency)
        self.ready = self._wait_until_running()

    def _wait_until_running(self, bound_s: float = START_BOUND_S) -> bool:
        """Wait until the stream's clock holds for STABLE_S (False if not within bound_s).

        Chunks queued before that would be placed by the callbacks that fill the buffer
        before the stream runs (here 5, then 1.4 s of nothing) and all come out late.
        """
        deadline = time.monotonic() + bound_s
        while self.clock.stable_s < STABLE_S:
            if time.monotonic() > deadline:
                logger.warning('the output stream has not settled after %g s; chunks may be '
                               'dropped as late until it does', bound_s)
                return False
            time.sleep(0.01)
        return True

    def _callback(self, outdata, frames: int, times, status) -> None:
        """Render one block: observe its DAC time, then the queue's frames for it.

        Never raises (an exception would abort the stream): a failure writes silence.
        """
        try:
            wall = self._now_s()
            if status.output_underflow:
                self.underflows += 1
                self.clock.reset()
                self.queue.restart()
            self.clock.observe(self._frame, wall, times.currentTime, times.outputBufferDacTime,
                               self.reported_latency_s)
            self.queue.render(outdata, self._frame)
        except Exception as exc:  # the stream must not die
            outdata.fill(0)
            self.errors += 1
            if self.errors == 1:
                logger.error('output callback failed: %s: %s', type(exc).__name__, exc)
        finally:
            self._frame += frames

    def close(self) -> None:
        """Stop and close the stream (what is queued is not played)."""
        try:
            self._stream.close()
        except Exception as exc:  # closing must not raise into a node's shutdown
            logger.warning('closing the output stream: %s', exc)
