<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>icub_contact_evaluator</name>
  <version>0.1.0</version>
  <description>Contact force evaluator: per-finger contact from the fingertip taxels (high-pass force disturbance) and the Hall-effect distal joint sensing (paper section V-B, eqs. 18-21).</description>
  <maintainer email="maintainers@icub-grasp.example.org">icub-grasp maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>icub_grasp_interfaces</exec_depend>
  <exec_depend>icub_hand_description</exec_depend>
  <exec_depend>icub_node_runner</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
