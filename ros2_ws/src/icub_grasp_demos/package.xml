<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>icub_grasp_demos</name>
  <version>0.1.0</version>
  <description>Experiments A and B of Su et al. and the Towers of Hanoi demo: rclpy clients driving the planner, controller, evaluator and simulator nodes.</description>
  <maintainer email="maintainers@icub-grasp.example.org">icub-grasp maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>icub_grasp_interfaces</exec_depend>
  <exec_depend>icub_hand_description</exec_depend>
  <exec_depend>icub_grasp_planner</exec_depend>
  <exec_depend>icub_hand_sim</exec_depend>
  <exec_depend>icub_node_runner</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
