"""The ``ros2`` driver: a robot that lives on a ROS 2 graph (rmw_zenoh), hosted by aisd."""
