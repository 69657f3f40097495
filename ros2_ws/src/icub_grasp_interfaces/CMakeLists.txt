cmake_minimum_required(VERSION 3.8)
project(icub_grasp_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(shape_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TactileArray.msg"
  "msg/FingerContact.msg"
  "msg/ContactState.msg"
  "msg/SceneObject.msg"
  "msg/ObjectPoses.msg"
  "srv/SetScene.srv"
  "srv/SaveSnapshot.srv"
  "action/PlanGrasp.action"
  "action/ExecuteGrasp.action"
  DEPENDENCIES std_msgs geometry_msgs sensor_msgs shape_msgs trajectory_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
