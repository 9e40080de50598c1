"""Phantom Omni (Geomagic Touch) teleoperation of the PA10.

The core modules (everything outside ``nodes/``) never import ``rclpy``. This first release ships
the simulated Omni's scripted operator motions (:mod:`pa10_teleop.scripted`) and the ``omni_sim``
node that publishes them with the CRTK names of phantom_omni.md 3.11; the teleop bridge builds on it.
"""
