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

"""A real sound server without hardware: a private PulseAudio with a null sink, recorded.

:class:`PulseServer` starts ``pulseaudio`` in a folder of its own (``XDG_RUNTIME_DIR``) with
one null sink, the default, and stops it by its process id. PortAudio (sounddevice) plays
into it through ALSA's ``pulse`` plugin; :class:`SinkRecorder` records the sink's monitor
with ``parec`` and knows, for every recorded sample, the wall time it reached the sink: a
sample cannot arrive before it exists, so (arrival - samples so far / rate) of every block
is at or after the time of sample 0, and the lowest of them, window by window
(:data:`ENVELOPE_WINDOW_S`) and interpolated between, is that time. Not one smallest value
over the whole recording: while a PortAudio client plays, the null sink's clock runs off the
wall clock's (150-180 ppm fast here, steadily), so one value fits one end of a recording
only (tone bursts placed by DAC time came up to 16 ms early at the other end of 90 s,
drifting 0.18 ms/s; window by window within 0.3 ms throughout); and a recording that lost
samples (600 ms once, with the naive peer) is placed again after the gap instead of all
that follows being off by it. That is when the null sink rendered the sample, which
it does up to its configured latency (``pactl list sinks``: 5 ms here, the monitor's
request) ahead of its own clock, the one PortAudio's DAC time is on, so the smallest of
those estimates is early by that latency: :meth:`SinkRecorder.time_of` adds it back (without
it, tone bursts placed by DAC time were heard 5-10 ms early at loads of 1-30 on 2 cores;
with it, within 1.6 ms: 24 bursts at a load of 22). Used by the tests (the
``pulse_server`` fixture) and the audio benchmark. Needs the Debian packages pulseaudio,
pulseaudio-utils, libasound2-plugins (scripts/setup.sh installs them).
"""

import os
import pathlib
import re
import shutil
import signal
import subprocess
import tempfile
import threading
import time

import numpy as np

#: Rate of the null sink and of the recording [Hz].
SINK_RATE = 48000
SINK = 'gesture_synth_test'


def missing_tools() -> list:
    """Return the tools of the sound server that are not installed."""
    return [t for t in ('pulseaudio', 'parec', 'pactl') if shutil.which(t) is None]


class PulseServer:
    """A private PulseAudio server with a null sink; a context manager.

    ``env`` holds what a client process needs to find it (also put into ``os.environ``
    while it runs, for PortAudio in this process and for node processes started from it).
    """

    def __init__(self):
        self.folder = pathlib.Path(tempfile.mkdtemp(prefix='pulse_'))
        self.folder.chmod(0o700)
        socket = self.folder / 'pulse' / 'native'
        self.env = {'XDG_RUNTIME_DIR': str(self.folder), 'PULSE_SERVER': f'unix:{socket}'}
        self._saved = {}
        self.pid = None

    def __enter__(self):
        env = dict(os.environ, **self.env)
        socket = self.env['PULSE_SERVER'][len('unix:'):]
        subprocess.run(['pulseaudio', '-n', '--daemonize=yes', '--exit-idle-time=-1',
                        '--disallow-exit', '--use-pid-file=yes',
                        '-L', f'module-native-protocol-unix socket={socket}',
                        '-L', f'module-null-sink sink_name={SINK} rate={SINK_RATE} channels=1'],
                       env=env, check=True, capture_output=True, timeout=30)
        self.pid = int((self.folder / 'pulse' / 'pid').read_text().split()[0])
        subprocess.run(['pactl', 'set-default-sink', SINK], env=env, check=True,
                       capture_output=True, timeout=30)
        for key, value in self.env.items():
            self._saved[key] = os.environ.get(key)
            os.environ[key] = value
        return self

    def __exit__(self, *exc):
        for key, value in self._saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        if self.pid is not None:
            _stop(self.pid)
        shutil.rmtree(self.folder, ignore_errors=True)
        return False


def _stop(pid: int, bound_s: float = 10.0) -> None:
    """Stop the process ``pid`` (SIGTERM, SIGKILL after ``bound_s``) and wait for it to go."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.kill(pid, sig)
        except ProcessLookupError:
            return
        deadline = time.monotonic() + bound_s
        while time.monotonic() < deadline:
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                return
            time.sleep(0.02)


#: The recording is placed by its lowest block in each window this long [s].
ENVELOPE_WINDOW_S = 2.0


class SinkRecorder:
    """Record the null sink's monitor (``parec``) while in the ``with`` block.

    After it: ``samples`` (float, [-1, 1], mono at SINK_RATE) and ``time_of(k)``, the wall
    time [s] sample k reached the sink (on ``time.time``, ROS's system clock).
    """

    def __init__(self, server: PulseServer):
        self.server = server
        self._blocks, self._arrivals = [], []
        self.samples = np.zeros(0)
        self.t0 = None
        self._envelope = None           # (sample index, time of sample 0) per window
        self.render_ahead_s = 0.0

    def __enter__(self):
        env = dict(os.environ, **self.server.env)
        # zeros played all along: a null sink's monitor sends nothing while nothing plays,
        # and the recording must be one unbroken stream for time_of
        with open('/dev/zero', 'rb') as zeros:
            self._keeper = subprocess.Popen(
                ['pacat', '--playback', '--raw', '--format=s16le', f'--rate={SINK_RATE}',
                 '--channels=1', '--latency-msec=20'], stdin=zeros,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        self._proc = subprocess.Popen(
            ['parec', '-d', f'{SINK}.monitor', '--format=s16le', f'--rate={SINK_RATE}',
             '--channels=1', '--latency-msec=5', '--raw'],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env)
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()
        self.render_ahead_s = self._configured_latency(env)
        return self

    @staticmethod
    def _configured_latency(env: dict, bound_s: float = 10.0) -> float:
        """Return the sink's configured latency [s] once the recording asked for its own."""
        deadline = time.monotonic() + bound_s
        while True:
            out = subprocess.run(['pactl', 'list', 'sinks'], env=env, capture_output=True,
                                 text=True, timeout=30).stdout
            found = re.search(r'Latency: \d+ usec, configured (\d+) usec', out)
            if (found and int(found.group(1)) <= 20_000) or time.monotonic() > deadline:
                return int(found.group(1)) * 1e-6 if found else 0.0
            time.sleep(0.05)

    def _read(self) -> None:
        while True:
            block = self._proc.stdout.read1(4096)
            if not block:
                return
            self._arrivals.append(time.time())
            self._blocks.append(block)

    def __exit__(self, *exc):
        for proc in (self._proc, self._keeper):
            proc.terminate()
            proc.wait(timeout=10)
        self._thread.join(timeout=10)
        self._proc.stdout.close()
        raw = b''.join(self._blocks)
        raw = raw[:len(raw) // 2 * 2]
        self.samples = np.frombuffer(raw, '<i2').astype(float) / 32768.0
        ends = np.cumsum([len(b) for b in self._blocks]) // 2
        if len(ends):
            self._envelope = _lower_envelope(ends.astype(float),
                                             np.array(self._arrivals) - ends / SINK_RATE)
            self.t0 = float(self._envelope[1][0])
        return False

    def time_of(self, k) -> float:
        """Return the wall time [s] at which recorded sample k is played by the sink's clock."""
        k = np.asarray(k, dtype=float)
        return np.interp(k, *self._envelope) + self.render_ahead_s + k / SINK_RATE


def _lower_envelope(x: np.ndarray, y: np.ndarray,
                    window: float = None) -> tuple:
    """Return the lowest point (x, y) of each window of ``window`` samples (x increasing)."""
    window = ENVELOPE_WINDOW_S * SINK_RATE if window is None else window
    k = np.floor((x - x[0]) / window).astype(int)
    starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
    lows = [a + int(np.argmin(y[a:b])) for a, b in zip(starts, np.r_[starts[1:], len(x)])]
    return x[lows], y[lows]


def onsets(x: np.ndarray, rate: int, *, threshold: float = 0.02,
           min_silence_s: float = 0.2) -> list:
    """Return the sample indices where sound starts after at least ``min_silence_s`` of quiet.

    Quiet is |x| <= threshold; each onset is the first loud sample after such a stretch
    (or the first loud sample of all).
    """
    loud = np.flatnonzero(np.abs(x) > threshold)
    if not len(loud):
        return []
    gaps = np.diff(loud) > min_silence_s * rate
    return [int(loud[0])] + [int(v) for v in loud[1:][gaps]]
