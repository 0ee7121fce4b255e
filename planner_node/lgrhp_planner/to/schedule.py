"""The contact schedule of a horizon of S steps (structure only, no numbers).

Footholds are numbered j = 0 .. S+1: j = 0 and 1 are where the step-0 swing foot and the
other foot start; j = s + 2 is the landing of step s. Even footholds belong to the step-0
swing foot, odd ones to the other foot. Step s has 3 phases: pre-swing (footholds s and
s+1 in contact), swing (s+1) and landing (s+1 and s+2); each has N_k knot intervals.
"""
from __future__ import annotations

from dataclasses import dataclass

PHASE_KINDS = ("pre_swing", "swing", "landing")


@dataclass(frozen=True)
class Schedule:
    num_steps: int
    knots_per_phase: int

    @property
    def num_phases(self) -> int:
        return 3 * self.num_steps

    @property
    def num_intervals(self) -> int:
        return self.num_phases * self.knots_per_phase

    @property
    def num_knots(self) -> int:
        return self.num_intervals + 1

    @property
    def num_footholds(self) -> int:
        return self.num_steps + 2

    def phase_kind(self, q: int) -> str:
        return PHASE_KINDS[q % 3]

    def contacts(self, q: int) -> tuple[int, ...]:
        """Footholds in contact during phase q."""
        s, kind = divmod(q, 3)
        return {0: (s, s + 1), 1: (s + 1,), 2: (s + 1, s + 2)}[kind]

    def phase_of_interval(self, k: int) -> int:
        return k // self.knots_per_phase

    def knots_of_phase(self, q: int) -> range:
        """Knots at the start and end of the phase's intervals, boundaries included."""
        return range(q * self.knots_per_phase, (q + 1) * self.knots_per_phase + 1)

    @staticmethod
    def stance_foothold(step: int) -> int:
        return step + 1

    @staticmethod
    def landing_foothold(step: int) -> int:
        return step + 2
