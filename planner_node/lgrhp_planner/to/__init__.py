"""The centroidal trajectory optimisation, TOWR-style: one small piece per variable set,
constraint family and cost (:mod:`.variables`, :mod:`.constraints`, :mod:`.costs`), put
together by a :class:`~.formulation.Formulation` that differs between the baseline RHP and
LG-RHP only in its horizon and terminal cost. Around it: the phase schedule
(:mod:`.schedule`), the symbolic NLP builder (:mod:`.nlp`), a cycle's problem (:mod:`.problem`)
as the NLP's inputs (:mod:`.parameters`), initial guesses (:mod:`.guess`), the solution as a
plan (:mod:`.extract`), the solver (:mod:`.solver_options`) and the deadline that stops it
(:mod:`.deadline`)."""
from lgrhp_core.cycle import LocalObjective
from lgrhp_core.plan import Plan
from lgrhp_planner.to.formulation import Formulation, baseline, lgrhp
from lgrhp_planner.to.problem import CycleProblem

__all__ = ["Formulation", "baseline", "lgrhp", "CycleProblem", "LocalObjective", "Plan"]
