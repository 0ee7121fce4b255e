"""The centroidal trajectory optimisation, TOWR-style: one small piece per variable set,
constraint family and cost (:mod:`.variables`, :mod:`.constraints`, :mod:`.costs`), put
together by a :class:`~.formulation.Formulation` that differs between the baseline RHP and
LG-RHP only in its horizon and terminal cost."""
from lgrhp_planner.to.formulation import Formulation, baseline, lgrhp
from lgrhp_core.cycle import LocalObjective
from lgrhp_planner.to.problem import CycleProblem
from lgrhp_core.plan import Plan

__all__ = ["Formulation", "baseline", "lgrhp", "CycleProblem", "LocalObjective", "Plan"]
