"""Shared infrastructure of the stack: no simulator, no open3d, no rclpy in the core modules."""
