"""Robot adapters: what turns a real robot's odometry and navigation stack into the topics the node set uses."""
