<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>icub_node_runner</name>
  <version>0.1.0</version>
  <description>What sits under the icub-grasp nodes: the one main loop (spin until SIGINT or SIGTERM, end with exit code 0, never turn a signal into a crash), its executor and readers, the launcher that starts and stops nodes, and per-job ROS domains.</description>
  <maintainer email="maintainers@icub-grasp.example.org">icub-grasp maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>domain_coordinator</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- icub_node_runner.parameters declares a node's parameters from its schema. -->
  <exec_depend>icub_hand_description</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
