"""The ROS 2 layer (rclpy, lgrhp_msgs): everything the nodes share about the middleware.

- :mod:`lgrhp_ros.topics`: every topic name and QoS profile of the graph, in one place.
- :mod:`lgrhp_ros.conversions`: lgrhp_msgs <-> the core types of :mod:`lgrhp_core`.
- :mod:`lgrhp_ros.runtime`: a node as a process (one shared ``main``), parameter helpers.
- :mod:`lgrhp_ros.executor`: the lean executor of the 500 Hz nodes.
- :mod:`lgrhp_ros.env`: the loopback-only environment and the run's own domain id.
- :mod:`lgrhp_ros.launch`: running the graph through ``ros_ws/launch_graph.sh``.
"""
