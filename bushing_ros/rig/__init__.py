"""The virtual test rig: campaign programs, actuator and load-cell models, the pull-style runner.

Nothing here imports rclpy: `nodes/rig_emulator.py` is a thin DDS shell around `runner.py`.
"""
