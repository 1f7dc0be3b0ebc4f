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


"""Packaging for gesture_synth: an ament_python ROS 2 package that also installs with pip."""

from glob import glob
import os

from setuptools import find_packages, setup

PACKAGE = 'gesture_synth'

NODES = {
    'audio_source': 'gesture_synth.nodes.audio_source:main',
    'mic_source': 'gesture_synth.nodes.mic_source:main',
    'prosody_node': 'gesture_synth.nodes.prosody_node:main',
    'decoder_node': 'gesture_synth.nodes.decoder_node:main',
    'player_node': 'gesture_synth.nodes.player_node:main',
    'gesture_pipeline': 'gesture_synth.nodes.pipeline_node:main',
    'dynamixel_arms': 'gesture_synth.nodes.dynamixel_node:main',
    'speech_gestures': 'gesture_synth.nodes.say_node:main',
    'audio_player': 'gesture_synth.nodes.audio_player:main',
}


def share(folder: str, pattern: str = '*'):
    """Install every file of ``folder`` matching ``pattern`` under share/<package>/<folder>."""
    files = [f for f in glob(os.path.join(folder, pattern)) if os.path.isfile(f)]
    return (os.path.join('share', PACKAGE, folder), files)


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'benchmarks']),
    package_data={PACKAGE: ['data/*.npz', 'data/*.yaml', 'data/*.wav']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        share('launch', '*.launch.py'),
        share('config', '*.yaml'),
        share('urdf'),
        share('examples', '*.wav'),
    ],
    python_requires='>=3.10',
    # What gesture_synth imports (test/test_dependencies.py checks both ways); package.xml
    # names the same packages by their rosdep keys.
    install_requires=[
        'numpy>=1.24',
        'scipy>=1.10',
        'scikit-learn>=1.1',
        'hmmlearn>=0.3,<0.4',
        'numba>=0.58',
        'soundfile>=0.12',
        'PyYAML>=6',
        'tqdm>=4.60',
        'joblib>=1.3',
        'threadpoolctl>=3',
        'matplotlib>=3.6',
        'Pillow>=9',
    ],
    extras_require={
        'dynamixel': ['dynamixel-sdk>=3.7.31'],
        'mic': ['sounddevice>=0.4'],
        'speaker': ['sounddevice>=0.4'],
        'render': ['imageio-ffmpeg>=0.4'],
        'bag': ['rosbags>=0.10'],
        # train --scheduler: the per-take work on a Dask cluster (joblib's dask backend)
        'cluster': ['dask[distributed]>=2023.1'],
        # librosa is only an oracle of the tests and benchmarks (YIN), not a runtime need
        'dev': [
            'pytest>=7', 'flake8>=6', 'flake8-docstrings', 'pep257', 'praat-parselmouth>=0.4',
            'dynamixel-sdk>=3.7.31', 'rosbags>=0.10', 'yourdfpy>=0.0.56', 'librosa>=0.10',
            'imageio-ffmpeg>=0.4', 'gaussian-hsmm==0.1.0', 'sounddevice>=0.4', 'catkin_pkg>=1',
            'dask[distributed]>=2023.1',
        ],
    },
    zip_safe=True,
    maintainer='gesture_synth maintainers',
    maintainer_email='maintainers@gesture-synth.org',
    description='Prosody-driven beat gesture synthesis (HSMM + unit selection) for ROS 2 robots.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'gesture-synth = gesture_synth.cli:run',
        ] + [f'{name} = {target}' for name, target in NODES.items()],
    },
)
