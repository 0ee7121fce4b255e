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


def test_a_benchmark_folder_is_not_resumed_under_another_config_patch(tmp_path, monkeypatch, capsys):
    """The runs record LGRHP_CONFIG_PATCH; resuming a folder under another patch would mix two
    settings in one table, so it is refused (naming both) before any graph starts."""
    import pytest

    from lgrhp_offline import bench_closed_loop

    (tmp_path / "closed_loop.json").write_text(json.dumps([{"case": "stand", "config_patch": ""}]))
    monkeypatch.setenv("LGRHP_CONFIG_PATCH", '{"planner": {"com_height": {"weight": 3000}}}')
    started = []
    monkeypatch.setattr(bench_closed_loop, "stand", lambda *a: started.append(a))
    with pytest.raises(SystemExit):
        bench_closed_loop.main(["--cs1-seeds", "--cs2-seeds", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert "made with LGRHP_CONFIG_PATCH=''" in err and '"weight": 3000' in err and not started
