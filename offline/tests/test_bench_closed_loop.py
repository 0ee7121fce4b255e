"""The closed-loop benchmark's tables (lgrhp_offline.bench_closed_loop) from its committed runs."""
from __future__ import annotations

import json
import math

from lgrhp_offline.bench_closed_loop import table, totals
from lgrhp_offline.paths import BENCHMARK_DIR


def test_a_run_that_never_walked_shows_dashes_not_nan():
    """A run whose every cycle missed its deadline has no tracking samples (NaN CoM RMS and landing
    error in its row): the tables say '-', never 'nan'."""
    rows = json.loads((BENCHMARK_DIR / "closed_loop.json").read_text())
    never = [r for r in rows if r["case"] != "stand" and r["steps_walked"] == 0 and math.isnan(r["com_rms_m"])]
    assert never, "the committed runs hold no run that never walked"
    text = table(never[:1], {}) + totals(never[:1], {})
    assert "nan" not in text.lower(), text
    assert "| - mm | - mm |" in text
