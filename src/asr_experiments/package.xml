<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>asr_experiments</name>
  <version>0.1.0</version>
  <description>Experiments of the active scene reconstruction stack on the simulated world: the headless runner, the evaluation table (asr_evaluate), data collection (asr_collect, local workers or Ray tasks), episode reports and map metrics against the scene's ground truth. Not part of a robot's install.</description>
  <maintainer email="maintainers@active-scene-recon.org">ASR maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>asr_common</exec_depend>
  <exec_depend>asr_msgs</exec_depend>
  <exec_depend>asr_bringup</exec_depend>  <!-- the launch files and profiles the headless runner reads -->
  <exec_depend>asr_sim_bridge</exec_depend>
  <exec_depend>asr_mapping</exec_depend>
  <exec_depend>asr_skeleton</exec_depend>
  <exec_depend>asr_policy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
