"""rosbag2 bags of the service: reading and writing (bag_io), replay, the bag maker."""
