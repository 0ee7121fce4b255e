"""The oracle network (4 hidden layers of 256 units, ReLU, torch), or an ensemble of them, and its checkpoints.

A checkpoint carries everything needed to use it: the weights, the input/output
normalisation, the feature spec version, the terrain family, and the hash of the data
manifest it was trained from. Loading checks all of it and fails with a clear message.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lgrhp_core.share import data_path
from lgrhp_oracle.features import FEATURE_SPEC_VERSION, OUTPUT_SIZE

#: the committed oracles, one per terrain family (the oracle node's data)
CHECKPOINT_DIR = data_path("lgrhp_oracle", "checkpoints", Path(__file__).resolve().parents[1] / "data" / "checkpoints")

HIDDEN_LAYERS = 4
HIDDEN_UNITS = 256

#: at inference, an input whose spread in the training data is below this (in its own unit: m,
#: m/s, kg m^2/s) is taken as constant: the CS1 data's angular momentum spreads by 1e-6, so
#: solver noise of 1e-5 in a start state would be 10 standard deviations off
INPUT_STD_FLOOR = 1e-3
#: and a normalised input beyond this many standard deviations is clipped to it: a state outside
#: the data's range gets the objective of the nearest state the oracle knows, not an extrapolation
INPUT_CLIP_STD = 5.0


class CheckpointError(RuntimeError):
    """A missing, corrupt or mismatched oracle checkpoint."""


#: which family's oracle serves the terrains of a family. CS2 has its own: on CS2's 20 validation
#: episodes the oracle trained on CS2 walks 20 (seeds 0, 1: 19), the CS2-any one 19. A terrain of
#: another family (flat, a custom file) is served by the CS1 oracle, trained on moderate slopes
ORACLE_OF_FAMILY = {"CS1": "CS1", "CS2": "CS2", "CS2-any": "CS2-any"}
ORACLE_FAMILIES = tuple(sorted(set(ORACLE_OF_FAMILY.values())))


def oracle_family(terrain_family: str) -> str:
    """The family whose oracle serves a terrain of ``terrain_family``."""
    return ORACLE_OF_FAMILY.get(terrain_family, "CS1")


def checkpoint_for_terrain(terrain_family: str, directory: str | Path = CHECKPOINT_DIR) -> Path:
    return checkpoint_path(oracle_family(terrain_family), directory)


def checkpoint_path(family: str, directory: str | Path = CHECKPOINT_DIR, suffix: str = ".pt") -> Path:
    """The oracle of a terrain family in ``directory``: ``oracle_<family>.pt`` (``suffix=".json"``:
    its metadata beside it)."""
    return Path(directory) / f"oracle_{family}{suffix}"


def make_network(input_size: int, output_size: int = OUTPUT_SIZE, members: int = 1):
    """The oracle's MLP; ``members`` > 1: a :class:`torch.nn.ModuleList` of that many MLPs, an
    ensemble whose prediction is their mean (:meth:`Oracle.predict`)."""
    import torch.nn as nn

    if members > 1:
        return nn.ModuleList([make_network(input_size, output_size) for _ in range(members)])
    layers, width = [], input_size
    for _ in range(HIDDEN_LAYERS):
        layers += [nn.Linear(width, HIDDEN_UNITS), nn.ReLU()]
        width = HIDDEN_UNITS
    layers.append(nn.Linear(width, output_size))
    return nn.Sequential(*layers)


def manifest_hash(manifest_path: Path) -> str:
    return hashlib.sha256(Path(manifest_path).read_bytes()).hexdigest()[:16]


@dataclass
class Oracle:
    """A trained oracle: ``predict(features (N, in)) -> outputs (N, 14)`` in physical units."""

    network: object
    in_mean: np.ndarray
    in_std: np.ndarray
    out_mean: np.ndarray
    out_std: np.ndarray
    metadata: dict
    # an ensemble's layers stacked over its members, built at the first prediction: one batched
    # matrix product per layer instead of one small one per member and layer (10 networks, one
    # objective: median 1.86 -> 0.97 ms, p99 2.97 -> 1.70 ms, ./lgrhp bench oracle --checkpoints)
    _stacked: list | None = field(default=None, repr=False, compare=False)

    @property
    def members(self) -> int:
        """How many networks: 1, or an ensemble's size."""
        import torch.nn as nn

        return len(self.network) if isinstance(self.network, nn.ModuleList) else 1

    def predict(self, features: np.ndarray) -> np.ndarray:
        """(N, 14): the network's outputs, an ensemble's mean."""
        return self.predict_members(features).mean(axis=0)

    def predict_members(self, features: np.ndarray) -> np.ndarray:
        """(members, N, 14): each network's outputs (one row for a single network)."""
        import torch

        x = (np.atleast_2d(features) - self.in_mean) / np.maximum(self.in_std, INPUT_STD_FLOOR)
        x = torch.as_tensor(np.clip(x, -INPUT_CLIP_STD, INPUT_CLIP_STD), dtype=torch.float32)
        with torch.no_grad():
            if self.members == 1:
                y = self.network(x).numpy()[None]
            else:
                h = x.expand(self.members, *x.shape)
                layers = self._layers()
                for i, (weight, bias) in enumerate(layers):
                    h = torch.baddbmm(bias, h, weight)  # (members, N, out)
                    if i < len(layers) - 1:
                        h = torch.relu(h)
                y = h.numpy()
        return y * self.out_std + self.out_mean

    def _layers(self) -> list:
        """[(weights (members, in, out), biases (members, 1, out))] per layer of an ensemble (its
        members are :func:`make_network`'s Linear-ReLU stacks)."""
        import torch
        import torch.nn as nn

        if self._stacked is None:
            linear = [[m for m in net if isinstance(m, nn.Linear)] for net in self.network]
            self._stacked = [(torch.stack([layers[i].weight.T for layers in linear]).contiguous(),
                              torch.stack([layers[i].bias for layers in linear])[:, None, :])
                             for i in range(len(linear[0]))]
        return self._stacked

    def save(self, path: Path) -> None:
        import torch

        torch.save({"state_dict": self.network.state_dict(), "in_mean": self.in_mean, "in_std": self.in_std,
                    "out_mean": self.out_mean, "out_std": self.out_std, "metadata": self.metadata}, path)


def ensemble(oracles: list[Oracle]) -> Oracle:
    """One oracle of several trained on the same data (same normalisation): its prediction is
    their mean, :meth:`Oracle.predict_members` gives each one's."""
    import torch.nn as nn

    first = oracles[0]
    for o in oracles[1:]:
        if not (np.array_equal(o.in_mean, first.in_mean) and np.array_equal(o.out_std, first.out_std)):
            raise ValueError("an ensemble's members must be trained on the same data (their normalisations differ)")
    net = nn.ModuleList([o.network for o in oracles])
    meta = dict(first.metadata, ensemble_members=len(oracles),
                **{key: [o.metadata.get(key) for o in oracles] for key in ("seed", "epochs", "val_loss_best")})
    return Oracle(net, first.in_mean, first.in_std, first.out_mean, first.out_std, meta)


def load_oracle(path: Path, family: str | None = None, manifest: Path | None = None) -> Oracle:
    """Load a checkpoint; raises CheckpointError if it is missing, unreadable, of another
    feature spec, another terrain family, or (when ``manifest`` is given) other data."""
    import torch

    path = Path(path)
    if not path.exists():
        raise CheckpointError(f"oracle checkpoint not found: {path} (train one with ./lgrhp train)")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=False)
        meta = ckpt["metadata"]
    except Exception as exc:  # noqa: BLE001 - any unreadable file is the same fault for the user
        raise CheckpointError(f"oracle checkpoint {path} is unreadable: {exc}") from None
    if meta.get("feature_spec_version") != FEATURE_SPEC_VERSION:
        raise CheckpointError(f"oracle checkpoint {path} uses feature spec {meta.get('feature_spec_version')}, "
                              f"this code computes spec {FEATURE_SPEC_VERSION}: retrain")
    if family is not None and meta.get("family") != family:
        raise CheckpointError(f"oracle checkpoint {path} is for terrain family {meta.get('family')}, not {family}")
    if manifest is not None and meta.get("data_manifest_hash") != manifest_hash(manifest):
        raise CheckpointError(f"oracle checkpoint {path} was trained on other data than {manifest}")
    net = make_network(int(meta["input_size"]), members=int(meta.get("ensemble_members", 1)))
    net.load_state_dict(ckpt["state_dict"])
    net.eval()
    return Oracle(net, ckpt["in_mean"], ckpt["in_std"], ckpt["out_mean"], ckpt["out_std"], meta)
