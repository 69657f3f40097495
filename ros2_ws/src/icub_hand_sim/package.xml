<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>icub_hand_sim</name>
  <version>0.1.0</version>
  <description>MuJoCo model of the right iCub hand (tendon-coupled compliant fingers, 12-taxel fingertips) and hand_sim_node standing in for the iCub driver.</description>
  <maintainer email="maintainers@icub-grasp.example.org">icub-grasp maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>icub_grasp_interfaces</exec_depend>
  <exec_depend>icub_hand_description</exec_depend>
  <exec_depend>icub_node_runner</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-trimesh</exec_depend>
  <exec_depend>mujoco</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
