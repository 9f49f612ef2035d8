<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>asr_bringup</name>
  <version>0.1.0</version>
  <description>Launch files (ROS 2 YAML launch format) and the configuration of the whole active scene reconstruction node set: the profiles (full, reduced), the modes (free flying, ground robot), the real robot's and the replay's settings. explore, tour and demo run the simulated world and need asr_sim_bridge, which a robot's install leaves out.</description>
  <maintainer email="maintainers@active-scene-recon.org">ASR maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>

  <exec_depend>asr_common</exec_depend>
  <exec_depend>asr_mapping</exec_depend>
  <exec_depend>asr_skeleton</exec_depend>
  <exec_depend>asr_policy</exec_depend>
  <exec_depend>asr_robot</exec_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
