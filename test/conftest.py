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

"""Shared fixtures: a seeded generator, the real ZEGGS take, and espeak-ng speech."""

import importlib
import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]
ZEGGS = pathlib.Path(os.environ.get('GESTURE_SYNTH_ZEGGS',
                                    REPO.parent / 'shared' / 'data' / 'zeggs'))
ZEGGS_WAV = ZEGGS / '067_Speech_2_x_1_0.wav'
ZEGGS_BVH = ZEGGS / '067_Speech_2_x_1_0_30fps.bvh'


def unavailable(reason: str):
    """Skip a test whose tool or data is missing here; in CI (CI=true) fail it instead."""
    if os.environ.get('CI', '').lower() == 'true':
        pytest.fail(f'CI must provide this: {reason}')
    pytest.skip(reason, allow_module_level=True)


def require(module: str, why: str):
    """Import and return ``module``, or skip (fail in CI) through :func:`unavailable`.

    The one CI-strict replacement for ``pytest.importorskip``: an optional tool that is
    missing skips a test on a developer's machine but fails it in CI (CI=true), so that a
    missing install step cannot turn a check into a silent skip. ``why`` says how to get it.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        unavailable(f'{module} is not importable ({exc}): {why}')


@pytest.fixture
def rng():
    """Return a generator with a fixed seed, so that every test is repeatable."""
    return np.random.default_rng(20161011)


@pytest.fixture(scope='session')
def zeggs():
    """Return the paths of the real ZEGGS take (read at run time only; never committed)."""
    if not (ZEGGS_WAV.exists() and ZEGGS_BVH.exists()):
        unavailable(f'the ZEGGS take is not at {ZEGGS}; set GESTURE_SYNTH_ZEGGS')
    return {'wav': ZEGGS_WAV, 'bvh': ZEGGS_BVH}


def espeak(path: pathlib.Path, text: str, *, voice: str = 'en-us', speed: int = 160,
           pitch: int = 50) -> pathlib.Path:
    """Speak text into the WAV file path with espeak-ng and return the path."""
    exe = shutil.which('espeak-ng')
    if exe is None:
        pytest.fail('espeak-ng is not installed: run scripts/setup.sh')
    subprocess.run([exe, '-v', voice, '-s', str(speed), '-p', str(pitch), '-w', str(path), text],
                   check=True, capture_output=True)
    return path


#: Three sentences per espeak-ng voice, for speech with pauses the models never heard.
PAUSED_SENTENCES = {
    'en-us': ['The weather was fine this morning.',
              'We walked down to the harbour and watched the boats.',
              'Then it started to rain, so we went home.'],
    'en-gb': ['I would like a cup of tea, please.', 'The train to London leaves at nine.',
              'Do not forget your umbrella.'],
    'de': ['Das Wetter war heute morgen schön.', 'Wir gingen zum Hafen und sahen die Boote.',
           'Dann fing es an zu regnen.'],
    'fr': ['Il faisait beau ce matin.', 'Nous sommes allés au port pour voir les bateaux.',
           'Puis il a commencé à pleuvoir.'],
    'es': ['Hacía buen tiempo esta mañana.', 'Fuimos al puerto a ver los barcos.',
           'Luego empezó a llover.'],
    'it': ['Domani mattina andiamo al mercato a comprare frutta fresca e pane caldo.',
           'La biblioteca resta chiusa fino a lunedi per i lavori di restauro.',
           'Ho dimenticato le chiavi sul tavolo della cucina, puoi aprirmi la porta?'],
    'pt': ['O autocarro parte cedo, por isso temos de sair de casa antes das sete.',
           'A minha avó plantou laranjeiras no quintal quando era muito nova.',
           'Se chover amanhã, o concerto no parque será adiado para domingo.'],
    'nl': ['Gisteren fietsten we langs de kust tot de zon onderging achter de duinen.',
           'De bakker op de hoek verkoopt het lekkerste brood van de hele stad.',
           'Vergeet niet je paraplu mee te nemen, want het gaat vanmiddag regenen.'],
}


def speech_with_pauses(folder: pathlib.Path, voice: str) -> tuple:
    """Return (samples, rate) of PAUSED_SENTENCES[voice], each followed by 1 s of silence."""
    import numpy as np
    import soundfile
    parts = []
    for i, text in enumerate(PAUSED_SENTENCES[voice]):
        y, sr = soundfile.read(str(espeak(folder / f'{voice}_{i}.wav', text, voice=voice)))
        parts += [y, np.zeros(sr)]
    return np.concatenate(parts), sr


@pytest.fixture(scope='session')
def sentence_wav(tmp_path_factory):
    """Return a WAV of an espeak-ng sentence the model has never heard (another voice)."""
    path = tmp_path_factory.mktemp('speech') / 'sentence.wav'
    return espeak(path, 'Robots that move their arms while they talk are easier to follow, '
                        'and a beat on every stressed word makes the rhythm visible.',
                  voice='en-gb', speed=150, pitch=40)


@pytest.fixture(scope='session')
def synthetic_corpus(tmp_path_factory):
    """Return the folder of an 8-minute synthetic speaker (seed 7) with its truth."""
    from gesture_synth.corpus.synthetic import make_corpus
    out = tmp_path_factory.mktemp('corpus')
    make_corpus(out, minutes=8, seed=7, progress=False)
    return out


@pytest.fixture(scope='session')
def synthetic_model(synthetic_corpus, tmp_path_factory):
    """Return (model path, report, held-out recording) trained on all but the last take.

    The HSMM's states are the clusterer's classes here (no energy halves, no level stream,
    B counted per frame: the paper's model), so that the estimates can be checked against
    the synthetic speaker's known per-class truth; test_energy_classes trains the default.
    """
    from gesture_synth.model.training import find_recordings, train, TrainingSettings
    recordings = find_recordings(synthetic_corpus)
    model, report = train(recordings[:-1], TrainingSettings(
        seed=0, energy_classes=False, level_emission=False, emission_unit='frame'),
        progress=False)
    path = model.save(tmp_path_factory.mktemp('model') / 'synthetic.npz')
    return path, report, recordings[-1]


@pytest.fixture(scope='session')
def pulse_server():
    """Return a private PulseAudio server with a null sink (test/soundserver.py), stopped after.

    Skipped (failed in CI) only where the server's tools are not installed. PortAudio lists
    the devices once, when it starts: if sounddevice was imported before the server ran, it
    is restarted so that it sees the server's sink.
    """
    import sys
    from soundserver import missing_tools, PulseServer
    missing = missing_tools()
    if missing:
        unavailable(f'no sound server here ({", ".join(missing)} not installed): apt-get '
                    'install pulseaudio pulseaudio-utils libasound2-plugins (scripts/setup.sh)')
    with PulseServer() as server:
        sd = sys.modules.get('sounddevice')
        if sd is not None:
            sd._terminate()          # (sounddevice's own restart of PortAudio)
            sd._initialize()
        yield server
