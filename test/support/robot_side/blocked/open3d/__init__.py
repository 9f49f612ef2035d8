"""Stands in for open3d on a robot without it: importing it fails, as it would there."""

raise ImportError("open3d is not installed on this robot (test_robot_side.py)")
