cmake_minimum_required(VERSION 3.21)
project(choirbot_interfaces)

# Built by pip (scikit-build-core, see pyproject.toml) against the ros-jazzy-* wheels.
include("${CMAKE_CURRENT_SOURCE_DIR}/cmake/pip_rosidl.cmake")

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/NeighborData.msg"
  "msg/OptimizationData.msg"
  "msg/PositionTask.msg"
  "msg/PositionTaskArray.msg"
  "msg/SensedRobots.msg"
  "msg/SignedFullState.msg"
  "msg/SignedTwist.msg"
  "msg/SignedVector3.msg"
  "msg/TeamCommand.msg"
  "msg/TeamState.msg"
  "srv/PositionTaskService.srv"
  "srv/SpawnRobot.srv"
  "srv/TaskCompletionService.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)
pip_rosidl_fix_python_includes()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
