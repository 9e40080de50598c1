"""ROS node layer (thin: parameters, message conversion, calls into the core)."""
