"""Episode bags: rosbag2 folders with MCAP storage, written, inspected and repaired without ROS."""
