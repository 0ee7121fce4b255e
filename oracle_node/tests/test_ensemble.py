"""An ensemble oracle: its prediction is its members' mean, it survives a checkpoint round trip,
and its candidates are the mean then each member's objective."""
from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from lgrhp_core.stance import initial_start
from lgrhp_core.terrain_gen import generate_terrain
from lgrhp_oracle.features import NEXT_SURFACES, input_features, input_from_start, input_size
from lgrhp_oracle.model import CHECKPOINT_DIR, Oracle, ensemble, load_oracle
from lgrhp_oracle.predict import predict_candidates, predict_objective


def _member(base: Oracle, seed: int) -> Oracle:
    torch.manual_seed(seed)
    net = copy.deepcopy(base.network)
    with torch.no_grad():
        for p in net.parameters():
            p.add_(0.05 * torch.randn_like(p))  # members differ as separately trained ones do
    return Oracle(net, base.in_mean, base.in_std, base.out_mean, base.out_std, dict(base.metadata, seed=seed))


@pytest.fixture(scope="module")
def members():
    base = load_oracle(CHECKPOINT_DIR / "oracle_CS1.pt", family="CS1")
    return [_member(base, s) for s in range(3)]


def test_the_ensemble_predicts_its_members_mean(members, tmp_path):
    terrain = generate_terrain("CS1", 4)
    features = input_features(input_from_start(initial_start(terrain), terrain, NEXT_SURFACES))
    assert features.shape == (input_size(NEXT_SURFACES),)
    each = np.stack([m.predict(features) for m in members])
    assert np.ptp(each, axis=0).max() > 1e-4  # the members do differ
    both = ensemble(members)
    assert both.members == 3 and members[0].members == 1
    np.testing.assert_allclose(both.predict_members(features), each, atol=1e-6)
    np.testing.assert_allclose(both.predict(features), each.mean(axis=0), atol=1e-6)
    both.save(tmp_path / "oracle_CS1.pt")
    loaded = load_oracle(tmp_path / "oracle_CS1.pt", family="CS1")
    assert loaded.members == 3 and loaded.metadata["ensemble_members"] == 3 and loaded.metadata["seed"] == [0, 1, 2]
    np.testing.assert_allclose(loaded.predict(features), both.predict(features), atol=1e-6)


def test_candidates_are_the_mean_then_each_member(members):
    terrain = generate_terrain("CS1", 4)
    start = initial_start(terrain)
    both = ensemble(members)
    candidates, seconds = predict_candidates(both, terrain, start)
    assert len(candidates) == 4 and seconds > 0
    mean, _ = predict_objective(both, terrain, start)
    np.testing.assert_allclose(candidates[0].target_state, mean.target_state, atol=1e-9)
    for member, candidate in zip(members, candidates[1:]):
        own, _ = predict_objective(member, terrain, start)
        np.testing.assert_allclose(candidate.target_state, own.target_state, atol=1e-6)
        np.testing.assert_allclose(candidate.contact_pos_w, own.contact_pos_w, atol=1e-6)
    single, _ = predict_candidates(members[0], terrain, start)
    assert len(single) == 1  # a single network has one candidate


def test_members_of_other_data_are_refused(members):
    other = copy.copy(members[1])
    other.in_mean = members[1].in_mean + 1.0
    with pytest.raises(ValueError, match="same data"):
        ensemble([members[0], other])
