"""pa10_teleop: ROS-free core modules; the ROS node layer lives in pa10_teleop.nodes."""
