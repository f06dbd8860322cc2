cmake_minimum_required(VERSION 3.21)
project(choirbot_interfaces)

# Built by pip (scikit-build-core, see pyproject.toml) against the ros-jazzy-* wheels.
# Nothing has sourced a setup.bash: find the ament prefixes through Python.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
execute_process(
  COMMAND "${Python3_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/cmake/ament_prefixes.py"
  OUTPUT_VARIABLE AMENT_PREFIXES
  COMMAND_ERROR_IS_FATAL ANY)
if(AMENT_PREFIXES STREQUAL "")
  message(FATAL_ERROR "No ament prefix (share/ament_index) visible to ${Python3_EXECUTABLE}: "
    "install the ros-jazzy-* wheels first")
endif()
message(STATUS "ament prefixes: ${AMENT_PREFIXES}")
list(PREPEND CMAKE_PREFIX_PATH ${AMENT_PREFIXES})
string(REPLACE ";" ":" _ament_prefix_env "${AMENT_PREFIXES}")
set(ENV{AMENT_PREFIX_PATH} "${_ament_prefix_env}")

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/NeighborData.msg"
  "msg/SensedRobots.msg"
  "srv/SpawnRobot.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

# The wheels' exported Python typesupport targets carry the include directories of the
# machine that built them (/opt/python/...); swap in this machine's Python and NumPy.
get_directory_property(_imported IMPORTED_TARGETS)
foreach(_target ${_imported})
  if(_target MATCHES "__rosidl_generator_py$")
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    list(FILTER _dirs EXCLUDE REGEX "^/opt/python/")
    list(APPEND _dirs ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
    set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_dirs}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
