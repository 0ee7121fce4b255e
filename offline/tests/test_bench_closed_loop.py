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


def test_windows_are_counted_over_those_the_ground_truth_walks():
    """The totals count the windows walked over all runs and over the runs whose terrain the
    ground truth walks offline; a run that walked its window and fell later counts in the first
    of the two ground-truth columns only."""
    base = {"case": "x", "family": "CS2", "method": "lgrhp", "mode": "synchronized", "cycles": 10, "on_time": 10,
            "deadlines_missed": 0, "fallbacks": 0, "episode_steps": 12, "window_end": 8, "contact_minima": None}
    rows = [dict(base, terrain="CS2_00001", steps_walked=12, fell=False),   # walkable, walked
            dict(base, terrain="CS2_00002", steps_walked=9, fell=True),     # walkable, window walked, fell after
            dict(base, terrain="CS2_00003", steps_walked=5, fell=True),     # walkable, fell in the window
            dict(base, terrain="CS2_00004", steps_walked=12, fell=False)]   # the ground truth fails it
    ground_truth = {"CS2_00001": True, "CS2_00002": True, "CS2_00003": True, "CS2_00004": False}
    line = totals(rows, {}, ground_truth).splitlines()[2]
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[8:13] == ["2/4", "3/4", "2/3", "1/3", "2/4"], cells
    # without ground-truth rollouts of these terrains the two columns say so
    cells = [c.strip() for c in totals(rows, {}, {}).splitlines()[2].strip("|").split("|")]
    assert cells[10:12] == ["-", "-"], cells
