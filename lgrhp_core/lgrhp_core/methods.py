"""The planning methods: one identifier each (parameters, CLI options, formulation names) and
the display name the tables and result keys use.

    identifier   formulation id    display name
    lgrhp        lgrhp             LG-RHP
    baseline     baseline_ph<N>    baseline <N>-step PH
    ground-truth baseline_ph3      ground truth 3-step PH   (the data set's planner, offline)
    lgrhp-perfect lgrhp            LG-RHP (perfect oracle)  (offline: the ground truth's objective)
    lgrhp-checked lgrhp            LG-RHP (next-step check) (offline: lgrhp_planner.lookahead)

``lgrhp-perfect`` is LG-RHP whose oracle is the ground truth itself: each cycle solves the 3-step
PH from the cycle's start and hands its executed step's end state to LG-RHP. No learned oracle
can do better, so it is the ceiling of the oracle, as the ground truth is the ceiling of the
method's data.

``lgrhp-checked`` (beyond the paper) is LG-RHP whose oracle's candidate objectives (an ensemble's
mean, then each member's) are tried in turn until one leaves a next step that converges
(:mod:`lgrhp_planner.lookahead`).
"""
from __future__ import annotations

LGRHP = "lgrhp"
BASELINE = "baseline"
GROUND_TRUTH = "ground-truth"
LGRHP_PERFECT = "lgrhp-perfect"
LGRHP_CHECKED = "lgrhp-checked"
#: the methods the planner node runs
PLANNER_METHODS = (LGRHP, BASELINE)
#: the methods the offline evaluation compares
EVALUATED_METHODS = (LGRHP, BASELINE, GROUND_TRUTH, LGRHP_PERFECT, LGRHP_CHECKED)

#: the ground truth's prediction horizon (the data set's planner)
GROUND_TRUTH_PREDICTION_STEPS = 3
#: the baseline the paper compares LG-RHP with on each family
PAPER_BASELINE_PREDICTION_STEPS = {"CS1": 1, "CS2": 2, "CS2-any": 2}


def paper_baseline_steps(family: str) -> int:
    return PAPER_BASELINE_PREDICTION_STEPS.get(family, 1)


def formulation_id(method: str, prediction_steps: int = 1) -> str:
    """``lgrhp`` or ``baseline_ph<N>`` (the TO formulation's name, the planner benchmark's key)."""
    if method in (LGRHP, LGRHP_PERFECT, LGRHP_CHECKED):
        return LGRHP
    steps = GROUND_TRUTH_PREDICTION_STEPS if method == GROUND_TRUTH else prediction_steps
    return f"baseline_ph{steps}"


def display_name(method: str, prediction_steps: int = 1) -> str:
    """The name in tables and result keys: ``LG-RHP``, ``baseline 2-step PH``, ``ground truth 3-step PH``."""
    if method == LGRHP:
        return "LG-RHP"
    if method == LGRHP_PERFECT:
        return "LG-RHP (perfect oracle)"
    if method == LGRHP_CHECKED:
        return "LG-RHP (next-step check)"
    if method == GROUND_TRUTH:
        return f"ground truth {GROUND_TRUTH_PREDICTION_STEPS}-step PH"
    if method == BASELINE:
        return f"baseline {prediction_steps}-step PH"
    raise ValueError(f"unknown method {method!r} (expected one of {', '.join(EVALUATED_METHODS)})")
