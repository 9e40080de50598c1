"""pa10_driver: ROS-free core modules; the ROS node layer lives in pa10_driver.nodes."""
