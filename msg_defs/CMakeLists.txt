cmake_minimum_required(VERSION 3.16)
project(segman_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)
find_package(diagnostic_msgs REQUIRED)
find_package(action_msgs REQUIRED)

# ROS wheels from the package index were built in a manylinux container: their exported Python
# type-support targets name include directories of that container's interpreter. Point them at
# this interpreter's Python and NumPy headers instead (harmless on a regular ROS install).
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
function(segman_fix_python_includes target)
  if(NOT TARGET ${target})
    return()
  endif()
  get_target_property(dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
  if(NOT dirs)
    return()
  endif()
  set(fixed "")
  foreach(dir IN LISTS dirs)
    if(dir MATCHES "^/opt/python/")
      list(APPEND fixed ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
    else()
      list(APPEND fixed ${dir})
    endif()
  endforeach()
  list(REMOVE_DUPLICATES fixed)
  set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${fixed}")
endfunction()
foreach(dep builtin_interfaces std_msgs geometry_msgs trajectory_msgs diagnostic_msgs action_msgs
            unique_identifier_msgs service_msgs)
  segman_fix_python_includes(${dep}::${dep}__rosidl_generator_py)
endforeach()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Agent.msg"
  "msg/Body.msg"
  "msg/Bounds.msg"
  "msg/Box.msg"
  "msg/PhaseTime.msg"
  "msg/PickPlaceStep.msg"
  "msg/PlanStatistics.msg"
  "msg/Scene.msg"
  "srv/PlanManipulation.srv"
  "action/PlanManipulation.action"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs trajectory_msgs diagnostic_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
