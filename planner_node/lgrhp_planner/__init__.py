"""Centroidal multi-contact planning for Talos.

- :mod:`lgrhp_planner.kinematics`: CoM kinematic polytopes derived from the Talos model.
- :mod:`lgrhp_planner.to`: the trajectory optimisation, composed of small pieces
  (variables, constraint families, costs) by a formulation (baseline or LG-RHP).
- :mod:`lgrhp_planner.checker`: residuals of every constraint family of a plan.
- :mod:`lgrhp_planner.rhp`: the receding-horizon cycle loop with time budgets.
- :mod:`lgrhp_planner.planner_node`: the rclpy node.
"""
