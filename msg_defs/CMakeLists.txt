cmake_minimum_required(VERSION 3.16)
project(uav_dmpc_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

# The ROS 2 PyPI wheels export *__rosidl_generator_py targets whose include path
# points into the wheels' build container (/opt/python/...). On a regular ROS
# install that path is valid and this block changes nothing; elsewhere it drops
# the dead entries and adds this interpreter's Python and NumPy headers instead.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
foreach(_pkg std_msgs geometry_msgs builtin_interfaces)
  set(_target "${_pkg}::${_pkg}__rosidl_generator_py")
  if(TARGET ${_target})
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(_dirs)
      list(FILTER _dirs EXCLUDE REGEX "^/opt/python/")
    else()
      set(_dirs "")
    endif()
    list(APPEND _dirs ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
    set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_dirs}")
  endif()
endforeach()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/PredictedTrajectory.msg"
  "msg/SwarmMetrics.msg"
  "msg/AgentStatus.msg"
  "msg/DropCount.msg"
  "msg/Obstacle.msg"
  "msg/ObstacleArray.msg"
  "msg/Formation.msg"
  "msg/SwarmCommand.msg"
  DEPENDENCIES std_msgs geometry_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
