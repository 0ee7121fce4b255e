"""Training one oracle per terrain family (``./lgrhp train``).

Samples from the data set's shards become (features, targets) in the contact-foot frame;
each sample is used with its left/right mirror image; a fixed split by terrain seed
(:func:`lgrhp_offline.datagen.is_validation_seed`) gives training and validation sets; Adam on the MSE of the
normalised outputs with early stopping on the validation loss; the best network is saved
with its metadata (:mod:`lgrhp_oracle.model`).

With several ``--seeds`` one network is trained per seed and the one whose LG-RHP walks the
most episodes of the validation terrains is kept (ties: the lower validation loss). The
training seed alone moves CS2's validation episodes by about a tenth, more than the loss shows.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from lgrhp_offline.datagen import DATA_DIR, is_validation_seed, read_shard
from lgrhp_offline.executors import add_executor_arguments
from lgrhp_oracle.features import FEATURE_SPEC_VERSION, OracleInput, input_features, mirrored_sample, output_targets
from lgrhp_oracle.model import CHECKPOINT_DIR, Oracle, checkpoint_path, ensemble, make_network, manifest_hash


def load_samples(data_dir: Path, family: str, mirror: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(features (N, in), targets (N, 14), terrain seed (N,)) of a family."""
    shards = sorted((Path(data_dir) / family).glob("shard_*.npz"))
    if not shards:
        raise FileNotFoundError(f"no {family} shards in {data_dir} (run ./lgrhp datagen)")
    return samples_from_shards(shards, mirror)


def samples_from_shards(shards: list[Path], mirror: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(features, targets, terrain seed) of the samples in shards named ``shard_<seed>.npz``;
    with ``mirror`` each sample is followed by its left/right mirror image (same seed, so a
    terrain and its mirror image are on the same side of the validation split)."""
    xs, ys, seeds = [], [], []
    for shard in shards:
        d = read_shard(shard)  # ShardError names a truncated shard or one of another spec
        seed = int(Path(shard).stem.split("_")[1])
        for i in range(len(d["cycle"])):
            inp = OracleInput(int(d["swing_foot"][i]), d["x0"][i], d["foot_pos_w"][i], d["stand_surfaces_w"][i],
                              d["next_surfaces_w"][i], d["goal_com_pos_w"][i])
            sample = (inp, d["target_state"][i], d["target_contact_w"][i], d["target_durations_s"][i])
            for variant in (sample, mirrored_sample(*sample)) if mirror else (sample,):
                xs.append(input_features(variant[0]))
                ys.append(output_targets(*variant))
                seeds.append(seed)
    return np.array(xs), np.array(ys), np.array(seeds)


def train(x: np.ndarray, y: np.ndarray, groups: np.ndarray, family: str, manifest: Path | None,
          epochs: int = 300, patience: int = 30, lr: float = 1e-3, batch: int = 256, seed: int = 0,
          log=print) -> tuple[Oracle, dict]:
    import torch

    torch.manual_seed(seed)
    torch.set_num_threads(1)
    rng = np.random.default_rng(seed)
    val = np.array([is_validation_seed(int(g)) for g in groups])
    if not val.any():  # too few terrains for the fixed split (tiny runs): a seeded tenth of them
        unique = np.unique(groups)
        val_groups = set(rng.choice(unique, size=max(1, len(unique) // 10), replace=False).tolist())
        val = np.array([g in val_groups for g in groups])
    if val.all():
        val[: len(val) // 2] = False
    in_mean, in_std = x[~val].mean(0), x[~val].std(0) + 1e-6
    out_mean, out_std = y[~val].mean(0), y[~val].std(0) + 1e-6
    xt = torch.as_tensor((x - in_mean) / in_std, dtype=torch.float32)
    yt = torch.as_tensor((y - out_mean) / out_std, dtype=torch.float32)
    net = make_network(x.shape[1])
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    lossf = torch.nn.MSELoss()
    tr_idx = np.flatnonzero(~val)
    va = torch.as_tensor(np.flatnonzero(val))

    def val_loss() -> float:
        net.eval()
        with torch.no_grad():
            return float(lossf(net(xt[va]), yt[va]))

    initial = val_loss()
    best, best_state, since, history = initial, {k: v.clone() for k, v in net.state_dict().items()}, 0, []
    for epoch in range(epochs):
        net.train()
        perm = rng.permutation(tr_idx)
        for i in range(0, len(perm), batch):
            idx = torch.as_tensor(perm[i:i + batch])
            opt.zero_grad()
            loss = lossf(net(xt[idx]), yt[idx])
            loss.backward()
            opt.step()
        v = val_loss()
        history.append(v)
        if v < best - 1e-6:
            best, best_state, since = v, {k: t.clone() for k, t in net.state_dict().items()}, 0
        else:
            since += 1
            if since >= patience:
                break
    net.load_state_dict(best_state)
    net.eval()
    meta = {"feature_spec_version": FEATURE_SPEC_VERSION, "family": family, "input_size": int(x.shape[1]),
            "data_manifest_hash": manifest_hash(manifest) if manifest and Path(manifest).exists() else "",
            "samples_train": int((~val).sum()), "samples_val": int(val.sum()), "epochs": len(history),
            "val_loss_initial": initial, "val_loss_best": best, "trained": time.strftime("%Y-%m-%d %H:%M:%S")}
    log(f"{family}: {meta['samples_train']} train / {meta['samples_val']} val samples, {len(history)} epochs, "
        f"validation loss {initial:.4f} (untrained) -> {best:.4f}")
    return Oracle(net, in_mean, in_std, out_mean, out_std, meta), {"val_history": history}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="./lgrhp train", description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, default=DATA_DIR)
    parser.add_argument("--families", nargs="+", help="default: every family the data set has shards of")
    parser.add_argument("--epochs", type=int, default=300)
    parser.add_argument("--out", type=Path, default=CHECKPOINT_DIR)
    parser.add_argument("--no-mirror", action="store_true", help="train without the left/right mirror images")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0],
                        help="torch and shuffling seeds; with several, keep the oracle whose LG-RHP walks the most "
                             "validation episodes (offline rollouts, about 1 min per seed and family on 2 workers)")
    parser.add_argument("--ensemble", action="store_true",
                        help="save one oracle of all the seeds' networks (their mean; the candidates of "
                             "./lgrhp evaluate --methods lgrhp-checked) instead of choosing one")
    add_executor_arguments(parser, 2, "parallel validation rollouts")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    families = args.families or sorted(d.name for d in args.data.iterdir() if d.is_dir() and any(d.glob("shard_*.npz")))
    for family in families:
        x, y, groups = load_samples(args.data, family, mirror=not args.no_mirror)
        command = (f"./lgrhp train --families {family} --seeds {' '.join(map(str, args.seeds))}"
                   + " --no-mirror" * args.no_mirror + " --ensemble" * args.ensemble)
        path = checkpoint_path(family, args.out)
        candidates = []
        for seed in args.seeds:
            oracle, _ = train(x, y, groups, family, args.data / "manifest.json", epochs=args.epochs, seed=seed)
            oracle.metadata.update(mirror_augmented=not args.no_mirror, seed=seed, command=command)
            episodes = _validation_episodes(oracle, family, args) if len(args.seeds) > 1 and not args.ensemble else None
            candidates.append((oracle, episodes))
        if args.ensemble:
            candidates = [(ensemble([o for o, _ in candidates]), None)]
        elif len(candidates) > 1:
            selection = {str(o.metadata["seed"]): {**e, "val_loss": o.metadata["val_loss_best"]} for o, e in candidates}
            for candidate, _ in candidates:
                candidate.metadata["seed_selection"] = selection
            candidates.sort(key=lambda c: (-c[1]["succeeded"], c[0].metadata["val_loss_best"]))
        oracle = candidates[0][0]
        oracle.save(path)
        checkpoint_path(family, args.out, ".json").write_text(json.dumps(oracle.metadata, indent=1) + "\n")
        print(f"wrote {path} (seed {oracle.metadata['seed']})")
    return 0


def _validation_episodes(oracle: Oracle, family: str, args: argparse.Namespace) -> dict:
    """The candidate's LG-RHP episodes on the validation terrains (it is saved for the rollout
    workers, then removed)."""
    from lgrhp_offline.rollouts import validation_episodes

    path = args.out / f"oracle_{family}_seed{oracle.metadata['seed']}.pt"
    oracle.save(path)
    try:
        episodes = validation_episodes(path, family, args.data, args.workers, args.scheduler)
    finally:
        path.unlink()
    print(f"{family} seed {oracle.metadata['seed']}: LG-RHP walks {episodes['succeeded']} of {episodes['episodes']} "
          f"validation episodes (the ground truth {episodes['ground_truth_walks']}), validation loss "
          f"{oracle.metadata['val_loss_best']:.4f}")
    return episodes
