"""Stands in for asr_sim_bridge on a robot without it: importing it fails, as it would there."""

raise ImportError("asr_sim_bridge is not installed on this robot (test_robot_side.py)")
