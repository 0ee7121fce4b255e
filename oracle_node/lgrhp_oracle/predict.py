"""Using a trained oracle: a cycle start in, a world-frame local objective out."""
from __future__ import annotations

import time

from lgrhp_core.cycle import CycleStart, LocalObjective, phase_duration_bounds
from lgrhp_core.terrain import Terrain
from lgrhp_oracle.features import NEXT_SURFACES, decode_outputs, input_features, input_from_start
from lgrhp_oracle.model import Oracle


def predict_objective(oracle: Oracle, terrain: Terrain, start: CycleStart) -> tuple[LocalObjective, float]:
    """(objective, inference time [s]); raises ValueError on bad input."""
    t0 = time.perf_counter()
    inp = input_from_start(start, terrain, NEXT_SURFACES)
    out = oracle.predict(input_features(inp))[0]
    x, p, t = decode_outputs(inp, out, phase_duration_bounds())
    return LocalObjective(x, p, t), time.perf_counter() - t0


def predict_candidates(oracle: Oracle, terrain: Terrain, start: CycleStart) -> tuple[list[LocalObjective], float]:
    """(objectives, inference time [s]): the oracle's objective first, then, for an ensemble,
    each member's own; raises ValueError on bad input."""
    t0 = time.perf_counter()
    inp = input_from_start(start, terrain, NEXT_SURFACES)
    members = oracle.predict_members(input_features(inp))[:, 0]
    outputs = [members.mean(axis=0)] + (list(members) if len(members) > 1 else [])
    objectives = [LocalObjective(*decode_outputs(inp, out, phase_duration_bounds())) for out in outputs]
    return objectives, time.perf_counter() - t0


def oracle_provider(oracle: Oracle, terrain: Terrain):
    """An RhpLoop objective provider backed by the learned oracle."""

    def provide(start: CycleStart):
        try:
            return predict_objective(oracle, terrain, start)
        except ValueError:
            return None, 0.0

    return provide


def candidate_provider(oracle: Oracle, terrain: Terrain):
    """A :class:`lgrhp_planner.lookahead.CheckedLoop` candidate provider backed by the learned
    oracle: a start -> (objectives, oracle time [s]), no objectives on bad input."""

    def provide(start: CycleStart):
        try:
            return predict_candidates(oracle, terrain, start)
        except ValueError:
            return [], 0.0

    return provide
