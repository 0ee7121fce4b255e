"""Data generation writes resumable shards of ground-truth samples and a manifest."""
from __future__ import annotations

import json

import numpy as np

from lgrhp_core.config import load_config
from lgrhp_core.terrain_gen import generate_terrain
from lgrhp_offline.datagen import ground_truth_settings, is_test_seed, main
from lgrhp_oracle.features import NEXT_SURFACES


def test_tiny_datagen_run_and_resume(tmp_path, monkeypatch, capsys):
    assert main(["--cs1", "2", "--cs2", "0", "--max-cycles", "2", "--workers", "1", "--out", str(tmp_path)]) == 0
    shards = sorted((tmp_path / "CS1").glob("shard_*.npz"))
    assert [p.name for p in shards] == ["shard_00000.npz", "shard_00001.npz"]
    d = np.load(shards[0])
    assert d["x0"].shape == (2, 9) and d["next_surfaces_w"].shape == (2, NEXT_SURFACES, 4, 3)
    terrain = generate_terrain("CS1", 0)
    # the first sample starts from rest on the start patches and lands on the first step's surface
    np.testing.assert_allclose(d["x0"][0, 3:], 0.0)
    landing = terrain.surface(terrain.sequence[2][1])
    assert landing.contains(d["target_contact_w"][0], tol_m=1e-6)
    np.testing.assert_allclose(d["next_surfaces_w"][0, 0], landing.vertices_w)
    # each cycle starts where the previous target state ended
    np.testing.assert_allclose(d["x0"][1], d["target_state"][0], atol=1e-9)
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["samples"] == 4 and set(manifest["terrains"]) == {"CS1/0", "CS1/1"}
    mtime = shards[0].stat().st_mtime_ns
    # a run stopped after writing a shard but before the manifest: the resumed run lists it
    del manifest["terrains"]["CS1/1"]
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    assert main(["--cs1", "2", "--cs2", "0", "--max-cycles", "2", "--workers", "1", "--out", str(tmp_path)]) == 0
    assert shards[0].stat().st_mtime_ns == mtime  # resumed: nothing recomputed
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert set(manifest["terrains"]) == {"CS1/0", "CS1/1"} and manifest["samples"] == 4
    assert not manifest["families"]["CS1"]["pending_training_seeds"]
    assert is_test_seed(4) and not is_test_seed(3)
    # the manifest says what the ground truth was made under; other settings do not extend it
    assert manifest["ground_truth_settings"] == ground_truth_settings()
    assert manifest["ground_truth_settings"]["planner.com_height"] == "off"
    assert manifest["ground_truth_settings"]["planner.double_support_s"] == list(load_config()["planner"]["double_support_s"])
    # a manifest from before the CoM height cost was recorded: made without it, so it resumes
    del manifest["ground_truth_settings"]["planner.com_height"]
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    assert main(["--cs1", "2", "--cs2", "0", "--max-cycles", "2", "--workers", "1", "--out", str(tmp_path)]) == 0
    assert shards[0].stat().st_mtime_ns == mtime
    monkeypatch.setenv("LGRHP_CONFIG_PATCH", json.dumps({"contact": {"cop_margin_m": 0.02}}))
    load_config.cache_clear()
    try:
        assert main(["--cs1", "3", "--cs2", "0", "--max-cycles", "2", "--workers", "1", "--out", str(tmp_path)]) == 2
    finally:
        monkeypatch.delenv("LGRHP_CONFIG_PATCH")
        load_config.cache_clear()
    out = capsys.readouterr().out
    assert "contact.cop_margin_m: 0.0 there, 0.02 now" in out and "another --out" in out
    assert not (tmp_path / "CS1" / "shard_00002.npz").exists()


def test_a_truncated_shard_or_one_of_another_spec_is_named_and_made_again(tmp_path, capsys):
    import pytest

    from lgrhp_offline.datagen import ShardError, read_shard
    from lgrhp_offline.train import load_samples

    args = ["--cs1", "2", "--cs2", "0", "--max-cycles", "1", "--workers", "1", "--out", str(tmp_path)]
    assert main(args) == 0
    good, cut = tmp_path / "CS1" / "shard_00000.npz", tmp_path / "CS1" / "shard_00001.npz"
    good_bytes = good.read_bytes()
    cut.write_bytes(cut.read_bytes()[: cut.stat().st_size // 2])  # a copy cut short
    with pytest.raises(ShardError, match=r"shard_00001\.npz is unreadable"):
        load_samples(tmp_path, "CS1")
    # resumed: the truncated shard is set aside (not deleted) and made again, the good one kept
    assert main(args) == 0
    assert "shard_00001.npz is unreadable" in capsys.readouterr().out
    assert (tmp_path / "CS1" / "shard_00001.npz.broken").exists() and good.read_bytes() == good_bytes
    assert read_shard(cut)["x0"].shape == (1, 9) and load_samples(tmp_path, "CS1")[0].shape[0] == 4
    # a shard of another spec (other next-surface count), and one without a column
    cols = dict(read_shard(good))
    np.savez_compressed(good, **{**cols, "next_surfaces_w": np.zeros((1, NEXT_SURFACES + 1, 4, 3))})
    with pytest.raises(ShardError, match=r"shard_00000\.npz is of another spec: next_surfaces_w"):
        load_samples(tmp_path, "CS1")
    np.savez_compressed(good, **{k: v for k, v in cols.items() if k != "target_state"})
    with pytest.raises(ShardError, match="no column target_state"):
        read_shard(good)
