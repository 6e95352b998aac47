"""bushing_ros: a virtual nonlinear viscoelastic bushing and a virtual test rig for ROS 2."""

__version__ = "0.1.0"
