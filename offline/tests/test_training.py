"""A tiny end-to-end run: data set, training, checkpoint with metadata, loading checks."""
from __future__ import annotations

import numpy as np
import pytest

from lgrhp_offline.datagen import main as datagen_main
from lgrhp_offline.train import load_samples, train
from lgrhp_oracle.model import CheckpointError, load_oracle


def test_tiny_end_to_end(tmp_path):
    data = tmp_path / "data"
    assert datagen_main(["--cs1", "2", "--cs2", "0", "--max-cycles", "3", "--workers", "1", "--out", str(data)]) == 0
    x, y, groups = load_samples(data, "CS1")  # 3 cycles on each of 2 terrains, each with its mirror image
    assert x.shape[0] == y.shape[0] == 12 and len(set(groups)) == 2
    assert load_samples(data, "CS1", mirror=False)[0].shape[0] == 6
    oracle, info = train(x, y, groups, "CS1", data / "manifest.json", epochs=40, patience=40)
    assert oracle.metadata["val_loss_best"] < oracle.metadata["val_loss_initial"]
    path = tmp_path / "oracle_CS1.pt"
    oracle.save(path)
    back = load_oracle(path, family="CS1", manifest=data / "manifest.json")
    np.testing.assert_allclose(back.predict(x[:3]), oracle.predict(x[:3]), atol=1e-6)

    with pytest.raises(CheckpointError, match="not found"):
        load_oracle(tmp_path / "missing.pt")
    with pytest.raises(CheckpointError, match="terrain family CS1, not CS2"):
        load_oracle(path, family="CS2")
    (data / "manifest.json").write_text("{}")
    with pytest.raises(CheckpointError, match="other data"):
        load_oracle(path, manifest=data / "manifest.json")
    other_spec = tmp_path / "oracle_other_spec.pt"
    oracle.metadata["feature_spec_version"] = -1  # features computed another way than this code's
    oracle.save(other_spec)
    with pytest.raises(CheckpointError, match="uses feature spec -1"):
        load_oracle(other_spec, family="CS1")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="unreadable"):
        load_oracle(bad)


def test_several_seeds_keep_the_one_that_walks_the_most_validation_episodes(tmp_path):
    """Two seeds on four committed CS2-any terrains (3 and 13 are validation seeds): each candidate's
    LG-RHP rollouts are counted, the kept oracle is the best by (episodes, validation loss)."""
    import json
    import shutil

    from lgrhp_offline.datagen import DATA_DIR
    from lgrhp_offline.train import main

    data = tmp_path / "data"
    (data / "CS2-any").mkdir(parents=True)
    for seed in (0, 1, 3, 13):
        shutil.copy(DATA_DIR / "CS2-any" / f"shard_{seed:05d}.npz", data / "CS2-any")
    shutil.copy(DATA_DIR / "manifest.json", data)
    out = tmp_path / "ckpt"
    assert main(["--data", str(data), "--families", "CS2-any", "--seeds", "0", "1", "--epochs", "3",
                 "--workers", "1", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["oracle_CS2-any.json", "oracle_CS2-any.pt"]  # candidates removed
    meta = json.loads((out / "oracle_CS2-any.json").read_text())
    selection = meta["seed_selection"]
    assert sorted(selection) == ["0", "1"] and meta["command"] == "./lgrhp train --families CS2-any --seeds 0 1"
    for record in selection.values():
        assert record["episodes"] == 2 and 0 <= record["succeeded"] <= 2 and record["ground_truth_walks"] <= 2
    best = min(selection, key=lambda s: (-selection[s]["succeeded"], selection[s]["val_loss"]))
    assert meta["seed"] == int(best) and meta["val_loss_best"] == selection[best]["val_loss"]
    assert load_oracle(out / "oracle_CS2-any.pt", family="CS2-any").metadata["seed"] == int(best)
