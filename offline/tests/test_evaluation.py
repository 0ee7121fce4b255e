"""The evaluation's statistics, the CS2 episode window, and a tiny incremental-training run."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from lgrhp_core.cycle import FAILED, ONLINE, TIMEOUT, CycleReport
from lgrhp_core.terrain_gen import cycle_start_surfaces, episode_window, generate_terrain
from lgrhp_offline.evaluate import consecutive_online, mean_ci95, summarize
from lgrhp_planner.rhp import Episode, initial_start


def _episode(statuses, budget=2.0, total=0.5):
    ep = Episode()
    for i, s in enumerate(statuses):
        ep.reports.append(CycleReport(i, "m", 1, 0, s, budget, 0.001, total - 0.001, total, "ipopt/mumps", "ok", 10, 1.0))
    return ep


def test_summary_rates_streaks_and_outcomes():
    eps = [_episode([ONLINE] * 4), _episode([ONLINE, TIMEOUT, ONLINE, ONLINE]), _episode([ONLINE, ONLINE, FAILED])]
    assert [consecutive_online(e) for e in eps] == [4, 1, 2]
    r = summarize(eps)
    assert r["cycles"] == 11
    assert r["online_rate"] == pytest.approx(9 / 11) and r["timeout_rate"] == pytest.approx(1 / 11)
    assert r["offline_success_rate"] == pytest.approx(10 / 11) and r["fail_rate"] == pytest.approx(1 / 11)
    assert (r["episode_success_rate"], r["episode_timeout_rate"], r["episode_fail_rate"]) == pytest.approx((1 / 3,) * 3)
    assert r["mean_compute_s"] == pytest.approx(0.5) and r["mean_budget_s"] == pytest.approx(2.0)
    assert r["consecutive_online_mean"] == pytest.approx(7 / 3)


def test_ci95_matches_the_t_interval():
    mean, low, high = mean_ci95([1.0, 2.0, 3.0, 4.0])
    # t(0.975, 3) = 3.182446, sem = 1.290994 / 2
    assert mean == pytest.approx(2.5)
    assert high - mean == pytest.approx(3.182446 * 1.290994 / 2, rel=1e-5)
    assert mean - low == pytest.approx(high - mean)
    assert mean_ci95([5.0, 5.0]) == (5.0, 5.0, 5.0)


@pytest.mark.parametrize("seed", range(6))
def test_cs2_window_surrounds_the_large_slope(seed):
    terrain = generate_terrain("CS2", seed)
    first, count = episode_window(terrain)
    assert count == 6
    slopes = [terrain.surface(sid).slope_deg for _, sid in terrain.sequence[2 + first:2 + first + count]]
    large = int(np.argmax(slopes))
    assert slopes[large] >= 17.0 and sorted(slopes)[-2] <= 12.0 + 1e-9
    assert large == min(3, large + first)  # 3 cycles before the large slope unless the episode starts earlier
    assert episode_window(generate_terrain("CS1", seed)) == (0, 28)


def test_cycle_start_surfaces_agree_with_the_initial_start():
    terrain = generate_terrain("CS1", 0)
    start = initial_start(terrain)
    under, upcoming = cycle_start_surfaces(terrain, 0)
    assert under == start.foot_surface_ids and upcoming == start.next_surface_ids
    under3, upcoming3 = cycle_start_surfaces(terrain, 3)
    assert upcoming3 == upcoming[3:] and under3[terrain.sequence[4][0]] == terrain.sequence[4][1]


def test_tiny_incremental_run(tmp_path):
    """Iteration 0 on two CS2-any training terrains: rollouts recorded, a Table VI row written."""
    import shutil

    from lgrhp_offline.incremental import main
    from lgrhp_offline.train import CHECKPOINT_DIR

    ckpt = tmp_path / "checkpoints"
    ckpt.mkdir()
    shutil.copy(CHECKPOINT_DIR / "oracle_CS2-any.pt", ckpt / "oracle_CS2-any.pt")
    assert main(["--families", "CS2-any", "--limit", "2", "--iterations", "0", "--workers", "1",
                 "--out", str(tmp_path / "inc"), "--checkpoints", str(ckpt)]) == 0
    rows = json.loads((tmp_path / "inc" / "CS2-any" / "table_vi.json").read_text())
    assert len(rows) == 1 and rows[0]["iteration"] == 0 and rows[0]["terrains"] == 2
    rollouts = sorted((tmp_path / "inc" / "CS2-any" / "iter_00" / "rollouts").glob("*.json"))
    assert [p.stem for p in rollouts] == ["00000", "00001"]
    for p in rollouts:
        r = json.loads(p.read_text())
        assert r["cycles"] >= 1 and r["window"][1] == 6


def test_tiny_evaluation_run(tmp_path):
    """Two held-out CS1 terrains, two cycles each, on two workers: every table and file written."""

    from lgrhp_offline.evaluate import main

    assert main(["--families", "CS1", "--limit", "2", "--max-cycles", "2", "--workers", "2", "--out", str(tmp_path)]) == 0
    results = json.loads((tmp_path / "results.json").read_text())["results"]
    assert set(results) == {"CS1/LG-RHP", "CS1/baseline 1-step PH"}
    for summary in results.values():
        assert summary["episodes"] == 2 and 1 <= summary["cycles"] <= 4
        assert abs(summary["online_rate"] + summary["timeout_rate"] + summary["fail_rate"] - 1.0) < 1e-9
    with open(tmp_path / "episodes.csv") as f:
        episodes = list(csv.DictReader(f))
    # in the held-out order whichever worker finished first: seeds 4 and 9, each method once
    assert [(e["terrain"], e["method"]) for e in episodes] == [
        ("CS1_00004", "LG-RHP"), ("CS1_00004", "baseline 1-step PH"),
        ("CS1_00009", "LG-RHP"), ("CS1_00009", "baseline 1-step PH")]
    for name in ("tables.md", "cycles.csv", "compute_vs_budget.png", "success_rates.png"):
        assert (tmp_path / name).stat().st_size > 0
    # LG-RHP again, alone, merged: the baseline's rows are kept, LG-RHP's replaced (not doubled)
    assert main(["--families", "CS1", "--limit", "2", "--max-cycles", "2", "--methods", "lgrhp", "--merge",
                 "--out", str(tmp_path)]) == 0
    merged = json.loads((tmp_path / "results.json").read_text())["results"]
    assert merged["CS1/baseline 1-step PH"] == results["CS1/baseline 1-step PH"]
    with open(tmp_path / "episodes.csv") as f:
        assert sorted((e["terrain"], e["method"]) for e in csv.DictReader(f)) == sorted(
            (e["terrain"], e["method"]) for e in episodes)


def test_lgrhp_with_the_perfect_oracle(tmp_path):
    """lgrhp-perfect: LG-RHP fed the 3-step PH's objective from each cycle's own start."""
    from lgrhp_offline.evaluate import main

    assert main(["--families", "CS1", "--limit", "1", "--max-cycles", "2", "--methods", "lgrhp-perfect",
                 "--out", str(tmp_path)]) == 0
    results = json.loads((tmp_path / "results.json").read_text())["results"]
    assert set(results) == {"CS1/LG-RHP (perfect oracle)"}
    summary = results["CS1/LG-RHP (perfect oracle)"]
    assert summary["episodes"] == 1 and summary["cycles"] == 2 and summary["fail_rate"] == 0.0


def test_lgrhp_with_the_next_step_check(tmp_path):
    """lgrhp-checked: the committed (single-network) oracle's one candidate, every step checked."""
    from lgrhp_offline.evaluate import main

    assert main(["--families", "CS1", "--limit", "1", "--max-cycles", "3", "--methods", "lgrhp-checked",
                 "--out", str(tmp_path)]) == 0
    results = json.loads((tmp_path / "results.json").read_text())["results"]
    assert set(results) == {"CS1/LG-RHP (next-step check)"}
    summary = results["CS1/LG-RHP (next-step check)"]
    assert summary["episodes"] == 1 and summary["cycles"] == 3 and summary["fail_rate"] == 0.0
    with open(tmp_path / "cycles.csv") as f:
        cycles = list(csv.DictReader(f))
    assert len(cycles) == 3 and all(float(c["solve_time_s"]) >= 0 for c in cycles)
    # each cycle's message says which candidate it kept and why
    assert all(" of 1 " in c["message"] for c in cycles), [c["message"] for c in cycles]
    assert "(the last cycle: no next step to check)" in cycles[-1]["message"]


def test_csv_rows_merged_from_an_older_file_without_a_column(tmp_path):
    from lgrhp_offline.evaluate import write_csv

    write_csv(tmp_path / "cycles.csv", [{"cycle": 0, "status": "ONLINE"}, {"cycle": 1, "status": "FAILED", "message": "why"}])
    with open(tmp_path / "cycles.csv") as f:
        assert list(csv.DictReader(f)) == [{"cycle": "0", "status": "ONLINE", "message": ""},
                                           {"cycle": "1", "status": "FAILED", "message": "why"}]


def test_rates_on_the_episodes_the_ground_truth_walks():
    from lgrhp_offline.evaluate import GROUND_TRUTH, add_walkable_rates, format_tables

    outcomes = {"LG-RHP": ["success", "fail", "timeout", "fail"], GROUND_TRUTH: ["timeout", "timeout", "fail", "fail"]}
    rows = [{"family": "CS2", "terrain": f"CS2_{i:05d}", "method": m, "outcome": o}
            for m, os in outcomes.items() for i, o in enumerate(os)]
    results = {f"CS2/{m}": summarize([_episode([ONLINE])]) for m in outcomes}
    results["CS1/LG-RHP"] = summarize([_episode([ONLINE])])  # a family without the ground truth: no such rates
    add_walkable_rates(results, rows + [{"family": "CS1", "terrain": "CS1_00004", "method": "LG-RHP", "outcome": "success"}])
    assert "walkable_episodes" not in results["CS1/LG-RHP"]
    # the ground truth walks terrains 0 and 1 (late, but every cycle converged)
    lg = results["CS2/LG-RHP"]
    assert lg["walkable_episodes"] == 2 and lg["walkable_success_rate"] == 0.5 and lg["walkable_offline_success_rate"] == 0.5
    assert results[f"CS2/{GROUND_TRUTH}"]["walkable_offline_success_rate"] == 1.0
    assert GROUND_TRUTH + " walks offline" in format_tables(results)
    without = {"CS2/LG-RHP": summarize([_episode([ONLINE])])}
    add_walkable_rates(without, [r for r in rows if r["method"] == "LG-RHP"])
    assert "walkable_episodes" not in without["CS2/LG-RHP"] and "walks offline" not in format_tables(without)


def test_episodes_counted_by_the_large_slopes_downhill_direction():
    from lgrhp_core.terrain_gen import downhill_direction, large_slope_cycle
    from lgrhp_offline.evaluate import add_large_slope_columns, format_tables, success_by_downhill

    terrains = [generate_terrain("CS2", s) for s in (4, 9, 14)] + [generate_terrain("CS1", 4)]
    rows = [{"family": t.family, "terrain": t.name, "method": "LG-RHP", "outcome": o}
            for t, o in zip(terrains, ["success", "fail", "timeout", "success"])]
    # kept from an earlier run (--merge of another family): its terrain is made again from its name
    rows.append({"family": "CS2-any", "terrain": "CS2-any_00024", "method": "LG-RHP", "outcome": "fail"})
    add_large_slope_columns(rows, terrains)
    assert rows[3]["downhill_direction"] == ""
    kept = generate_terrain("CS2-any", 24)
    assert rows[4]["downhill_direction"] == downhill_direction(kept, 2 + large_slope_cycle(kept))[1] != ""
    for row, terrain in zip(rows[:3], terrains):
        assert row["downhill_direction"] == downhill_direction(terrain, 2 + large_slope_cycle(terrain))[1]
        assert row["large_slope_deg"] >= 17.0
    counts = success_by_downhill(rows[:4])
    assert list(counts) == [("CS2", "LG-RHP")]
    cells = counts[("CS2", "LG-RHP")]
    assert sum(c["episodes"] for c in cells.values()) == 3
    assert sum(c["success"] for c in cells.values()) == 1 and sum(c["walked"] for c in cells.values()) == 2
    assert "runs downhill" in format_tables({}, rows) and "runs downhill" not in format_tables({}, rows[3:4])


def test_tiny_frontier_run(tmp_path, monkeypatch):
    """./lgrhp frontier on one CS2-any window, two settings: each an evaluation of its own with its
    planner.lookahead patched in, the table, the compute's split and the plot written, and a
    second run resumes."""
    import shutil

    from lgrhp_offline.frontier import CYCLE_KINDS, SETTINGS, main, patched_env
    from lgrhp_offline.paths import EVALUATION_DIR

    base, out = tmp_path / "base", tmp_path / "frontier"
    (base / "ground_truth").mkdir(parents=True)
    for start in (EVALUATION_DIR / "ground_truth").glob("CS2-any_00004_cycle*.json"):
        shutil.copy2(start, base / "ground_truth")  # the window start: no ground truth solved here
    settings = ["plain", "no-fallback"]
    argv = ["--base", str(base), "--checkpoints", "oracle_node/data/checkpoints", "--out", str(out),
            "--cs2-any", "5", "--max-cycles", "2", "--settings", *settings]
    assert main(argv) == 0
    points = json.loads((out / "frontier.json").read_text())["points"]
    assert [p["key"] for p in points] == settings and points[0]["setting"] == "no check (plain LG-RHP)"
    for p in points:
        assert p["episodes"] == 1 and 0.0 < p["mean_compute_share"] < 1.0
        split = p["compute_by_kind"]
        assert set(split) <= set(CYCLE_KINDS)
        assert sum(k["share"] for k in split.values()) == pytest.approx(p["mean_compute_share"])
    assert set(points[0]["compute_by_kind"]) <= {"other", "failed"}  # plain LG-RHP's cycles have no check to name
    assert "other" not in points[1]["compute_by_kind"]  # every checked cycle named by its message
    with open(out / "no-fallback" / "cycles.csv") as f:
        assert {r["method"] for r in csv.DictReader(f)} == {"LG-RHP (next-step check)"}
    for key in settings:
        assert json.loads((out / key / "setting.json").read_text()) == SETTINGS[key][1]
        assert not (out / key / "ground_truth").exists()  # the base's copy, removed after the run
    assert (out / "frontier.png").stat().st_size > 0 and "| no fallback |" in (out / "frontier.md").read_text()
    # resumed: a setting with its result is not evaluated again
    stamp = (out / "no-fallback" / "results.json").stat().st_mtime_ns
    assert main(argv) == 0
    assert (out / "no-fallback" / "results.json").stat().st_mtime_ns == stamp
    # a folder of another setting is not overwritten
    (out / "no-fallback" / "setting.json").write_text("{}\n")
    with pytest.raises(SystemExit, match="holds no run of 'no-fallback'"):
        main(argv)
    # the caller's own patch is kept beside the setting's
    monkeypatch.setenv("LGRHP_CONFIG_PATCH", '{"contact": {"friction_coefficient": 0.5}, "planner": {"tol": 1}}')
    assert json.loads(patched_env({"max_iter": 40})["LGRHP_CONFIG_PATCH"]) == {
        "contact": {"friction_coefficient": 0.5}, "planner": {"tol": 1, "lookahead": {"max_iter": 40}}}
