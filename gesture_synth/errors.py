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

"""The package's exceptions: each message names the bad value and what would work.

Every error is a ``ValueError`` subclass so that callers that only know the standard
library still catch it; the command line turns them into one-line messages, no traceback.
Warnings of usable but doubtful input are ``UserWarning`` subclasses, so that a caller can
filter one kind by its class rather than by its message's words.
"""


class GestureSynthError(ValueError):
    """Base class of every error that gesture_synth raises on bad input."""


class ParameterError(GestureSynthError):
    """A parameter is out of its valid range or of the wrong type."""


class AudioError(GestureSynthError):
    """Speech audio that cannot be used: unreadable, silent, NaN, too short, wrong format."""


class MotionError(GestureSynthError):
    """Motion capture that cannot be used: unreadable BVH, missing arm joints, bad frame rate."""


class ModelFileError(GestureSynthError):
    """A model file that is corrupt, truncated, of a newer format, or not a model at all."""


class DecodingError(GestureSynthError):
    """An observation sequence that the model cannot explain (every path has zero probability)."""


class DynamixelError(GestureSynthError):
    """A servo bus failure: no answer, a bad reply, or a hardware-error status."""


class OutputError(GestureSynthError):
    """An output path that cannot be written: missing folder, not a regular file, no access."""


class Cancelled(GestureSynthError):
    """A piece of work (a TTS process, a queued synthesis) was cancelled before it ended."""


class ClippedAudioWarning(UserWarning):
    """Speech with too many samples at full scale: usable, its pitch and intensity distorted."""
