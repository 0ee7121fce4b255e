"""Shared LG-RHP domain code (pure Python: importing it needs no ROS).

- :mod:`lgrhp_core.config`: the one project configuration (robot, contact, terrain families).
- :mod:`lgrhp_core.talos`: the Talos model (Pinocchio) and the constants read from it.
- :mod:`lgrhp_core.terrain`: contact surfaces, terrains, validation, the terrain file format.
- :mod:`lgrhp_core.terrain_gen`: seeded CS1 / CS2 / flat terrain generators.
- :mod:`lgrhp_core.stance`: the start footholds (shared by planner and simulator).
- :mod:`lgrhp_core.frames`: contact-foot frame transforms.
- :mod:`lgrhp_ros.env`: loopback-only ROS 2 environment, domain ids.
- :mod:`lgrhp_ros.conversions`: lgrhp_msgs <-> core types (imports ROS lazily).
"""

LEFT = 0
RIGHT = 1
FOOT_NAMES = {LEFT: "left", RIGHT: "right"}
