<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>icub_hand_description</name>
  <version>0.1.0</version>
  <description>The one description of the right iCub hand: geometry, joints, motors, couplings, fingertip taxels.</description>
  <maintainer email="maintainers@icub-grasp.example.org">icub-grasp maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
