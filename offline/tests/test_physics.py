"""The loop through physics in one process (lgrhp_offline.physics): a planner's walk on flat
ground, the batch command's table and its resume."""
from __future__ import annotations

import json
import re

import numpy as np
import pytest

from lgrhp_core.cycle import ONLINE
from lgrhp_core.terrain_gen import generate_terrain
from lgrhp_offline import physics


def test_lgrhp_walks_flat_ground_through_physics():
    lines = []
    run = physics.walk(generate_terrain("flat", 0), "lgrhp", cycles=3, from_s=1.0, every_s=0.5, log=lines.append)
    assert run.fell_at_s is None and not run.failed and run.steps == 3, run.lines[-5:]
    assert [r.cycle for r in run.reports] == [0, 1, 2] and all(r.status == ONLINE for r in run.reports)
    assert sorted(run.plans) == [0, 1, 2]
    # the diagnostics: every 0.5 s from 1 s until the robot stood a second after the last step
    diagnostics = [line for line in lines if "nearest limit" in line]
    assert len(diagnostics) >= 10 and all(" measured " in line for line in diagnostics)
    assert all("moment about the CoM plan (" in line for line in diagnostics)
    # the reference is self-consistent: the plan's forces make the angular momentum rate it plans
    # (within interpolation, so judged on the median), and on flat ground the stance soles lie flat
    moments = [re.search(r"plan \(([-\d]+), ([-\d]+), ([-\d]+)\) plan's forces \(([-\d]+), ([-\d]+), ([-\d]+)\)", line)
               for line in diagnostics]
    gaps = [np.abs(np.array(m.groups()[:3], float) - np.array(m.groups()[3:], float)).max() for m in moments]
    assert np.median(gaps) <= 5.0, gaps
    tilts = [float(t) for line in diagnostics for t in re.findall(r"[LR] tilt ([\d.]+) deg", line)]
    assert tilts and np.median(tilts) < 0.5 and max(tilts) < 5.0, tilts  # a landing's impact tilts a sole ~2 deg
    assert run.end_s >= sum(p.executed_duration_s for p in run.plans.values()) + 1.3 + 1.0 - 0.01


def test_physics_command_table_trials_and_resume(tmp_path, capsys):
    args = ["--family", "flat", "--seeds", "0", "--method", "lgrhp", "--cycles", "2", "--workers", "1",
            "--out", str(tmp_path)]
    assert physics.main(args) == 0
    rows = json.loads((tmp_path / "physics.json").read_text())
    assert len(rows) == 1 and rows[0]["steps_walked"] == 2 and not rows[0]["fell"] and rows[0]["window_end"] == 2
    assert rows[0]["trial"] == 0
    # family, method, windows, trials, runs, window walked, episodes, fell, walked in every trial, failed cycles,
    # and the runs in which a link other than the feet touched the terrain (of them, fell)
    assert "| flat | LG-RHP | 1 | 1 | 1 | 1 | 1 | 0 | 1 | 0 | 0 (0) | 0 |" in (tmp_path / "physics.md").read_text()
    assert rows[0]["limb_contacts"] == []
    capsys.readouterr()
    assert physics.main(args) == 0  # resumed: nothing walked again
    assert json.loads((tmp_path / "physics.json").read_text()) == rows
    assert physics.main(args + ["--trials", "2"]) == 0  # only the second trial is walked
    rows2 = json.loads((tmp_path / "physics.json").read_text())
    assert rows2[0] == rows[0] and [r["trial"] for r in rows2] == [0, 1]
    text = (tmp_path / "physics.md").read_text()
    assert "| flat | LG-RHP | 1 | 2 | 2 | 2 | 2 | 0 | 1 | 0 | 0 (0) | 0 |" in text and "| 2/2 (2) | 2, 2 of 2 |" in text


def test_a_physics_folder_is_not_resumed_under_another_config_patch(tmp_path, monkeypatch, capsys):
    """The rows record LGRHP_CONFIG_PATCH; a rerun with another patch would mix two settings in
    one table, so it is refused, naming both."""
    store = tmp_path / "physics.json"
    store.write_text(json.dumps([{"family": "flat", "seed": 0, "method": "lgrhp", "prediction_steps": 1, "trial": 0,
                                  "config_patch": '{"controller": {"gains": {"com_kp": 30.0}}}'}]))
    monkeypatch.setenv("LGRHP_CONFIG_PATCH", '{"controller": {"gains": {"com_kp": 40.0}}}')
    with pytest.raises(SystemExit):
        physics.main(["--family", "flat", "--seeds", "0", "--cycles", "1", "--workers", "1", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert "com_kp\": 30.0" in err and "com_kp\": 40.0" in err and "use another --out" in err


def test_a_trial_nudges_the_start_and_trial_0_does_not():
    terrain = generate_terrain("flat", 0)
    still = physics.PhysicsLoop(terrain, 2).sim.state()[1]
    nudged = [physics.PhysicsLoop(terrain, 2, trial=k).sim.state()[1] for k in (1, 1, 2)]
    assert not still[0:2].any()
    assert 0 < abs(nudged[0][0:2]).max() < 5 * physics.TRIAL_BASE_SPEED_MPS
    assert (nudged[0] == nudged[1]).all() and (nudged[0] != nudged[2]).any()  # seeded by the trial
    assert (nudged[0][2:] == still[2:]).all()


def test_moment_about_a_point():
    """A foot's vertical load 2 cm to the left of the CoM rolls the robot to the right (+x moment),
    and a backward push at the sole, 0.8 m below the CoM, pitches it forward (+y)."""
    import numpy as np

    com = np.array([0.0, 0.0, 0.8])
    moment = physics.moment_about(com, [[0.0, 0.02, 0.0], [0.0, 0.0, 0.0]], [[0.0, 0.0, 500.0], [-10.0, 0.0, 0.0]])
    assert np.allclose(moment, [0.02 * 500.0, 0.8 * 10.0, 0.0])


def test_falls_with_a_limb_on_the_terrain_count_the_last_second_only():
    knee = ("leg_right_4_link", "surface_5")
    rows = [{"fell": True, "fell_at_s": 10.0, "limb_contacts_last": [[9.5, *knee]]},   # touched 0.5 s before
            {"fell": True, "fell_at_s": 10.0, "limb_contacts_last": [[8.0, *knee]]},   # 2 s before: not counted
            {"fell": False, "fell_at_s": None, "limb_contacts_last": [[9.9, *knee]]}]  # did not fall
    assert physics._limb_before_falls(rows) == "1"
    assert physics._limb_before_falls(rows + [{"fell": True, "fell_at_s": 3.0}]) == "?"  # a row from before the record
