<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>audio_common_msgs</name>
  <version>0.3.0</version>
  <description>Audio messages of ros-drivers/audio_common (AudioData, AudioDataStamped, AudioInfo), rebuilt from their definitions so that gesture_synth runs on a machine without a ROS distribution.</description>
  <maintainer email="maintainers@gesture-synth.org">gesture_synth maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>std_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
