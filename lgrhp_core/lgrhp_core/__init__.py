"""Shared LG-RHP domain code (pure Python: importing it needs no ROS).

- :mod:`lgrhp_core.config`: the one project configuration (robot, contact, terrain families).
- :mod:`lgrhp_core.talos`: the Talos model (Pinocchio) and the constants read from it.
- :mod:`lgrhp_core.terrain`: contact surfaces, terrains, validation, the terrain file format.
- :mod:`lgrhp_core.terrain_gen`: seeded CS1 / CS2 / flat terrain generators.
- :mod:`lgrhp_core.stance`: the start footholds (shared by planner and simulator).
- :mod:`lgrhp_core.frames`: contact-foot frame transforms.
- :mod:`lgrhp_core.cycle`: a cycle's start, local objective, report; the robot's step start.
- :mod:`lgrhp_core.plan`: a centroidal plan; :mod:`lgrhp_core.methods`: the method names.

The ROS side of these types (messages, topics, nodes) is :mod:`lgrhp_ros`.
"""

LEFT = 0
RIGHT = 1
FOOT_NAMES = {LEFT: "left", RIGHT: "right"}
