# rosdep keys for the Python packages that gesture_synth imports and that rosdep's own
# rosdistro/rosdep/python.yaml does not resolve on Ubuntu noble (Jazzy): hmmlearn and
# rosbags (export-bag) have no key there, python3-numba resolves only on bionic and focal.
# (soundfile has one: python3-soundfile, the Debian/Ubuntu package, ros/rosdistro#45168.)
# Add this file to rosdep's sources once (README, "ROS 2"):
#   echo "yaml file://$PWD/src/gesture_synth/rosdep/gesture_synth.yaml" |
#     sudo tee /etc/ros/rosdep/sources.list.d/50-gesture-synth.list && rosdep update
python3-hmmlearn-pip:
  debian:
    pip:
      packages: [hmmlearn]
  ubuntu:
    pip:
      packages: [hmmlearn]
python3-numba-pip:
  debian:
    pip:
      packages: [numba]
  ubuntu:
    pip:
      packages: [numba]
python3-rosbags-pip:
  debian:
    pip:
      packages: [rosbags]
  ubuntu:
    pip:
      packages: [rosbags]
espeak-ng:
  debian: [espeak-ng]
  ubuntu: [espeak-ng]
