"""Stands in for the experiments package on a robot without it: importing it fails, as it would there."""

raise ImportError("asr_experiments is not installed on this robot (test_robot_side.py)")
