cmake_minimum_required(VERSION 3.20)
project(pa10_msgs_py)

# Harmless on a real ROS install; needed against the PyPI wheels (see the file).
include(cmake/drop_missing_include_dirs.cmake)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/DriverState.msg"
  "msg/KinematicState.msg"
  "msg/ServoStatus.msg"
  "msg/TeleopStatus.msg"
  "srv/InverseDynamics.srv"
  "srv/SetMode.srv"
  "srv/SolveIK.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

# The shared Python helpers live next to the generated msg/srv modules. rosidl already calls
# ament_python_install_package(${PROJECT_NAME}), so install the plain modules into the same place.
_ament_cmake_python_get_python_install_dir()
file(GLOB _helpers CONFIGURE_DEPENDS RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" "${PROJECT_NAME}/*.py")
list(FILTER _helpers EXCLUDE REGEX "__init__\\.py$")
install(FILES ${_helpers} DESTINATION "${PYTHON_INSTALL_DIR}/${PROJECT_NAME}")

# Executables (the ros2 run layout: lib/<pkg>/<exe>).
install(PROGRAMS scripts/record scripts/play DESTINATION lib/${PROJECT_NAME})

if(BUILD_TESTING)
  find_package(ament_cmake_pytest REQUIRED)
  ament_add_pytest_test(test_pa10_msgs_py test)
endif()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
