<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gesture_synth</name>
  <version>0.1.0</version>
  <description>Prosody-driven beat gesture synthesis for robot arms and avatars (Bozkurt, Yemez and Erzin 2016): speech in, arm joint states out.</description>
  <maintainer email="maintainers@gesture-synth.org">gesture_synth maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS packages imported by gesture_synth/nodes -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>audio_common_msgs</exec_depend>
  <exec_depend>gesture_synth_interfaces</exec_depend>
  <exec_depend>dynamixel_sdk</exec_depend>
  <!-- started by launch/*.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rviz2</exec_depend>
  <exec_depend>audio_capture</exec_depend>
  <!-- Python packages of setup.py install_requires (and the extras: mic for mic_source,
       speaker for audio_player (sounddevice), bag for export-bag; not cluster, the Dask
       client of train's scheduler option); the -pip keys without a rosdep python.yaml
       entry are in rosdep/gesture_synth.yaml -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-sklearn</exec_depend>
  <exec_depend>python3-hmmlearn-pip</exec_depend>
  <exec_depend>python3-numba-pip</exec_depend>
  <exec_depend>python3-soundfile</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-joblib</exec_depend>
  <exec_depend>python3-threadpoolctl</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-sounddevice-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- the say action's text-to-speech -->
  <exec_depend>espeak-ng</exec_depend>

  <test_depend>ament_copyright</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>ament_xmllint</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
