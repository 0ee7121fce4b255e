"""MCAP bags of LG-RHP runs.

A run's bag is a rosbag2-style folder ``NAME/`` holding ``NAME_0.mcap`` (ros2msg schemas,
cdr messages, chunked) and, once the recording was closed cleanly, ``metadata.yaml``.
The folder opens with rosbags' rosbag2 reader; the .mcap file opens with the ``mcap``
library and its ROS 2 decoder, and with Foxglove.

- :mod:`lgrhp_bags.msgdefs`: full concatenated ``ros2msg`` definitions, as rosbag2 writes them.
- :mod:`lgrhp_bags.writer`: the bag writer (chunked MCAP + metadata.yaml).
- :mod:`lgrhp_bags.reader`: reading bags, including ones cut short by a crash.
- :mod:`lgrhp_bags.recorder_node`, :mod:`lgrhp_bags.player_node`: the rclpy nodes.
"""
