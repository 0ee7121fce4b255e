"""A tiny end-to-end run: data set, training, checkpoint with metadata, loading checks."""
from __future__ import annotations

import numpy as np
import pytest

from lgrhp_oracle.datagen import main as datagen_main
from lgrhp_oracle.model import CheckpointError, load_oracle
from lgrhp_oracle.train import load_samples, train


def test_tiny_end_to_end(tmp_path):
    data = tmp_path / "data"
    assert datagen_main(["--cs1", "3", "--cs2", "0", "--max-cycles", "4", "--workers", "1", "--out", str(data)]) == 0
    x, y, groups = load_samples(data, "CS1")  # 4 cycles on each of 3 terrains, each with its mirror image
    assert x.shape[0] == y.shape[0] == 24 and len(set(groups)) == 3
    assert load_samples(data, "CS1", mirror=False)[0].shape[0] == 12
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
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="unreadable"):
        load_oracle(bad)
