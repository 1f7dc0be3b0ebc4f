# Source this (`. scripts/ros_env.sh`) to use the ROS 2 wheels and the interface builds
# (audio_common_msgs, gesture_synth_interfaces) of scripts/setup_ros.sh from a shell (colcon,
# a node run by hand). The venv's python does not need it: setup_ros.sh put a .pth hook into
# the venv that does the same at start-up.
_gs_repo=$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)
_gs_venv=${GESTURE_SYNTH_VENV:-$_gs_repo/.venv}
_gs_libs=$(ls -d "$_gs_venv"/lib/python3.11/site-packages/ros_*.libs 2>/dev/null | tr '\n' ':')
export AMENT_PREFIX_PATH=$_gs_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}
export CMAKE_PREFIX_PATH=$_gs_venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}
export LD_LIBRARY_PATH=$_gs_venv/lib:$_gs_libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
for _gs_name in audio_common_msgs gesture_synth_interfaces; do
  _gs_pkg=$_gs_repo/build/ros_ws/install/$_gs_name
  export AMENT_PREFIX_PATH=$_gs_pkg:$AMENT_PREFIX_PATH
  export CMAKE_PREFIX_PATH=$_gs_pkg:$CMAKE_PREFIX_PATH
  export LD_LIBRARY_PATH=$_gs_pkg/lib:$LD_LIBRARY_PATH
  export PYTHONPATH=$_gs_pkg/lib/python3.11/site-packages${PYTHONPATH:+:$PYTHONPATH}
done
export PATH=$_gs_venv/bin:$PATH
unset _gs_repo _gs_venv _gs_pkg _gs_libs _gs_name
