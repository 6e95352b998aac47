"""Offline calibration: the paper's extrapolation method, a direct full-history fit, and
validation by the paper's Eq. 20. No ROS imports here."""
