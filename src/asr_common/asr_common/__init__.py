"""What every package and the robot need, without the simulator or open3d.

Plain modules (geometry, errors, ros_convert, sync, threads, names, graph_layout, logs,
node_params, node_config, bag, launch_description, supervisor) import no rclpy; the ROS
shell is node_runtime, map_saver and the recorder node.
"""
