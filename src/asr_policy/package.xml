<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>asr_policy</name>
  <version>0.1.0</version>
  <description>Viewpoint selection and the closed loop of the active scene reconstruction stack: policies, the decision loop, the policy node, and the headless runner, evaluation, data collection and episode reports.</description>
  <maintainer email="maintainers@active-scene-recon.org">ASR maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>asr_common</exec_depend>
  <exec_depend>asr_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>asr_mapping</exec_depend>  <!-- the headless runner and evaluation only; the policy node does not import it -->
  <exec_depend>asr_skeleton</exec_depend>  <!-- the headless runner only -->
  <exec_depend>asr_sim_bridge</exec_depend>  <!-- the headless runner, asr_evaluate, asr_collect and asr_episode_report (the ground truth); the policy node does not import it -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
