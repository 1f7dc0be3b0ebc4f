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
is at or after the time of sample 0, and the lowest of them, their lower convex hull over
the recording, is that time. A hull, not one smallest value: while a PortAudio client
plays, the null sink's clock runs off the wall clock's (150-180 ppm fast here, steadily),
so one value fits one end of a recording only (tone bursts placed by DAC time came up to
16 ms early at the other end of 90 s, drifting 0.18 ms/s; with the hull within 1 ms
throughout). That is when the null sink rendered the sample, which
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
        self._hull = None               # (sample index, time of sample 0) at the hull's corners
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
            self._hull = _lower_hull(ends.astype(float),
                                     np.array(self._arrivals) - ends / SINK_RATE)
            self.t0 = float(self._hull[1][0])
        return False

    def time_of(self, k) -> float:
        """Return the wall time [s] at which recorded sample k is played by the sink's clock."""
        k = np.asarray(k, dtype=float)
        return np.interp(k, *self._hull) + self.render_ahead_s + k / SINK_RATE


def _lower_hull(x: np.ndarray, y: np.ndarray) -> tuple:
    """Return the corners (x, y) of the lower convex hull of the points (x increasing)."""
    corners = []
    for p in zip(x.tolist(), y.tolist()):
        while len(corners) >= 2:
            (x1, y1), (x2, y2) = corners[-2], corners[-1]
            if (x2 - x1) * (p[1] - y1) - (y2 - y1) * (p[0] - x1) > 0:
                break                   # a left turn: the corner stays
            corners.pop()
        corners.append(p)
    cx, cy = (np.array(v) for v in zip(*corners))
    return cx, cy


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
