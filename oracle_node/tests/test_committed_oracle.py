"""The committed CS1 oracle drives LG-RHP over a committed held-out terrain."""
from __future__ import annotations

from pathlib import Path

from lgrhp_core.cycle import FAILED
from lgrhp_core.terrain import Terrain
from lgrhp_offline.datagen import is_test_seed
from lgrhp_oracle.model import CHECKPOINT_DIR, load_oracle
from lgrhp_oracle.predict import oracle_provider
from lgrhp_planner.checker import check_plan, violations
from lgrhp_planner.rhp import RhpLoop
from lgrhp_planner.to.formulation import lgrhp

TERRAINS = Path(__file__).resolve().parents[1] / "data" / "test_terrains"


def test_committed_oracle_drives_five_converged_cycles():
    terrain = Terrain.load(TERRAINS / "CS1_00004.json")
    assert is_test_seed(terrain.seed)  # never seen in training
    oracle = load_oracle(CHECKPOINT_DIR / "oracle_CS1.pt", family="CS1")
    loop = RhpLoop(lgrhp(), objective_provider=oracle_provider(oracle, terrain), online=False)
    episode = loop.run_episode(terrain, max_cycles=5)
    assert len(episode.reports) == 5 and all(r.status != FAILED for r in episode.reports), episode.stop_reason
    for plan in episode.plans:
        assert violations(check_plan(plan, terrain)) == {}
    assert episode.starts[-1].x0[0] > episode.starts[0].x0[0] + 1.0  # it walks forward
