"""pa10_dynamics: ROS-free core modules; the ROS node layer lives in pa10_dynamics.nodes."""
