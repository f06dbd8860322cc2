# Building a rosidl interface package with pip (scikit-build-core) against the
# ros-jazzy-* wheels instead of colcon. Shared by choirbot_interfaces and vendor/tf2_msgs.
#
#   include(.../pip_rosidl.cmake)      after project(), before find_package(ament_cmake)
#   pip_rosidl_fix_python_includes()   after rosidl_generate_interfaces()

# Nothing has sourced a setup.bash: find the ament prefixes through Python.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
execute_process(
  COMMAND "${Python3_EXECUTABLE}" "${CMAKE_CURRENT_LIST_DIR}/ament_prefixes.py"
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

# The wheels' exported Python typesupport targets carry the include directories of the
# machine that built them (/opt/python/...); swap in this machine's Python and NumPy.
function(pip_rosidl_fix_python_includes)
  get_directory_property(_imported IMPORTED_TARGETS)
  foreach(_target ${_imported})
    if(_target MATCHES "__rosidl_generator_py$")
      get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
      list(FILTER _dirs EXCLUDE REGEX "^/opt/python/")
      list(APPEND _dirs ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_dirs}")
    endif()
  endforeach()
endfunction()
