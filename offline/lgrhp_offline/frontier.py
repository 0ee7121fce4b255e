"""Episodes against compute for LG-RHP with the next-step check (``./lgrhp frontier``; beyond the
paper, CS2-any).

The check (:mod:`lgrhp_planner.lookahead`) spends its time in a few hard cycles: a check that
fails runs to ``planner.lookahead.max_iter`` iterations, and the 1-step-PH fallback after it runs
until it converges or reaches ``fallback_budget_fraction`` of the cycle's budget. Each setting
below is one ``./lgrhp evaluate --methods lgrhp-checked`` run on the held-out CS2-any windows
(one worker, its configuration patched through ``LGRHP_CONFIG_PATCH`` on top of the caller's
own patch, in a process of its own), into ``<out>/<key>/``; plain LG-RHP (no check) is run
the same way, so every point is of the same hour. Each run starts from a copy of ``--base``: an
evaluation folder with the ground truth's rows and window starts (so the walkable windows are
counted and no ground truth is solved again). Resumable: a setting whose folder has its result is
not run again. Results: ``<out>/frontier.{md,json,png}``, with where each setting's compute
goes (the cycles' kinds, from their messages).
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from lgrhp_core.config import PATCH_ENV
from lgrhp_core.methods import LGRHP, LGRHP_CHECKED, display_name

#: key (its folder, ``--settings``) -> (label, planner.lookahead settings: {} the configuration's own,
#: None plain LG-RHP without the check)
SETTINGS = {
    "plain": ("no check (plain LG-RHP)", None),
    "configured": ("configured", {}),
    "check-40": ("check 40 iterations", {"max_iter": 40}),
    "fallback-40": ("fallback 40% of the budget", {"fallback_budget_fraction": 0.4}),
    "check-40-fallback-40": ("check 40, fallback 40%", {"max_iter": 40, "fallback_budget_fraction": 0.4}),
    "check-30-fallback-30": ("check 30, fallback 30%", {"max_iter": 30, "fallback_budget_fraction": 0.3}),
    "no-fallback": ("no fallback", {"fallback_prediction_steps": 0}),
}
FAMILY = "CS2-any"
COPIED = ("results.json", "episodes.csv", "cycles.csv", "ground_truth")


def patched_env(settings: dict) -> dict:
    """The environment with ``settings`` merged into the caller's ``LGRHP_CONFIG_PATCH``'s
    ``planner.lookahead``."""
    patch = json.loads(os.environ.get(PATCH_ENV) or "{}")
    lookahead = patch.setdefault("planner", {}).setdefault("lookahead", {})
    lookahead.update(settings)
    return dict(os.environ, **{PATCH_ENV: json.dumps(patch)})


def method_of(key: str) -> str:
    return LGRHP if SETTINGS[key][1] is None else LGRHP_CHECKED


def result_row(folder: Path, method: str) -> dict | None:
    path = folder / "results.json"
    if not path.exists():
        return None
    return json.loads(path.read_text())["results"].get(f"{FAMILY}/{display_name(method)}")


#: a checked cycle's kind, from its status and message (lgrhp_planner.lookahead's wording)
CYCLE_KINDS = ("check passed", "the fallback's plan", "no candidate passed", "last cycle", "failed", "other")


def cycle_kind(row: dict) -> str:
    message = row["message"]
    if row["status"] == "FAILED":
        return "failed"
    if "no candidate passed" in message:  # before "passed the next-step check", which it contains
        return "no candidate passed"
    if "passed the next-step check" in message:
        return "check passed"
    if "the fallback (" in message and ") converged" in message:
        return "the fallback's plan"
    if "the last cycle" in message:
        return "last cycle"
    return "other"


def compute_by_kind(folder: Path, method: str) -> dict:
    """{kind: (cycles, their compute over all cycles' budget)} of ``method``'s cycles."""
    with open(folder / "cycles.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["family"] == FAMILY and r["method"] == display_name(method)]
    budget = sum(float(r["time_budget_s"]) for r in rows)
    cycles, compute = dict.fromkeys(CYCLE_KINDS, 0), dict.fromkeys(CYCLE_KINDS, 0.0)
    for r in rows:  # plain LG-RHP's cycles have no check to name: failed or other
        kind = cycle_kind(r) if method == LGRHP_CHECKED or r["status"] == "FAILED" else "other"
        cycles[kind] += 1
        compute[kind] += float(r["total_time_s"])
    return {kind: (cycles[kind], compute[kind] / budget) for kind in CYCLE_KINDS if cycles[kind]}


def run_setting(key: str, base: Path, out: Path, checkpoints: Path, evaluate_args: list[str]) -> dict:
    """One setting's evaluation into ``<out>/<key>/`` (skipped when that folder holds the result):
    its row. ``evaluate_args``: which windows (``./lgrhp evaluate``'s ``--cs2-any``, ``--limit``, ...)."""
    folder, method, settings = out / key, method_of(key), SETTINGS[key][1]
    if folder.exists():
        stamp = folder / "setting.json"
        if not stamp.exists() or json.loads(stamp.read_text()) != settings:
            raise SystemExit(f"frontier: {folder} holds no run of {key!r} (its setting.json differs or is missing); "
                             "remove it to run that setting")
    row = result_row(folder, method)
    if row is not None:
        return row
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "setting.json").write_text(json.dumps(settings) + "\n")
    for item in COPIED:
        source, target = base / item, folder / item
        if source.is_dir():
            shutil.copytree(source, target, dirs_exist_ok=True)
        elif source.exists():
            shutil.copy2(source, target)
    evaluate_args = [*evaluate_args, "--families", FAMILY, "--methods", method, "--merge",
                     "--checkpoints", str(checkpoints), "--workers", "1", "--out", str(folder)]
    code = "import sys; from lgrhp_offline.evaluate import main; sys.exit(main(sys.argv[1:]))"
    done = subprocess.run([sys.executable, "-P", "-c", code, *evaluate_args], env=patched_env(settings or {}))
    if done.returncode != 0:
        raise SystemExit(f"frontier: the evaluation of {key!r} exited {done.returncode}")
    row = result_row(folder, method)
    if row is None:
        raise SystemExit(f"frontier: the evaluation of {key!r} wrote no {FAMILY} row of {display_name(method)}")
    shutil.rmtree(folder / "ground_truth", ignore_errors=True)  # the base's window starts: a copy, not a result
    return row


def point(key: str, row: dict, split: dict) -> dict:
    label, settings = SETTINGS[key]
    return {"key": key, "setting": label, "lookahead": settings, "episodes": row["episodes"],
            "episode_success_rate": row["episode_success_rate"],
            "walkable_success_rate": row.get("walkable_success_rate"), "online_rate": row["online_rate"],
            "mean_compute_share": row["mean_compute_s"] / row["mean_budget_s"],
            "compute_by_kind": {kind: {"cycles": n, "share": share} for kind, (n, share) in split.items()}}


def format_table(points: list[dict]) -> str:
    lines = [f"# {FAMILY}: LG-RHP with the next-step check, episodes against mean compute", "",
             "| setting | planner.lookahead | windows walked | of those the ground truth walks | cycles on time "
             "| mean compute / budget |",
             "| --- | --- | --- | --- | --- | --- |"]
    for p in points:
        walkable = "-" if p["walkable_success_rate"] is None else f"{100 * p['walkable_success_rate']:.1f}%"
        settings = ("-" if p["lookahead"] is None
                    else ", ".join(f"{k}: {v}" for k, v in p["lookahead"].items()) or "(as configured)")
        lines.append(f"| {p['setting']} | {settings} | {100 * p['episode_success_rate']:.1f}% of {p['episodes']} "
                     f"| {walkable} | {100 * p['online_rate']:.1f}% | {100 * p['mean_compute_share']:.1f}% |")
    lines += ["", "Where the compute goes: each kind of cycle's compute over all the setting's cycles' budget "
              "(cycles of that kind in brackets; the kinds add up to the mean compute). The last column is a "
              "floor: the mean compute were the failed cycles and those no candidate passed (which failed "
              "next in these runs) to cost nothing.", "",
              "| setting | " + " | ".join(CYCLE_KINDS) + " | floor |", "| --- |" + " --- |" * (len(CYCLE_KINDS) + 1)]
    for p in points:
        split = p["compute_by_kind"]
        cells = [f"{100 * split[k]['share']:.1f}% ({split[k]['cycles']})" if k in split else "-" for k in CYCLE_KINDS]
        floor = p["mean_compute_share"] - sum(split[k]["share"] for k in ("failed", "no candidate passed") if k in split)
        lines.append(f"| {p['setting']} | " + " | ".join(cells) + f" | {100 * floor:.1f}% |")
    return "\n".join(lines)


def plot(points: list[dict], path: Path, targets: tuple[float, float] = (0.70, 0.10)) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 4.8))
    xs = [100 * p["mean_compute_share"] for p in points]
    ys = [100 * p["episode_success_rate"] for p in points]
    x_lim = (0.0, max(xs + [100 * targets[1]]) * 1.15)
    y_lim = (min(ys + [100 * targets[0]]) - 5.0, 100.0)
    ax.fill_between([x_lim[0], 100 * targets[1]], 100 * targets[0], y_lim[1], color="tab:green", alpha=0.12,
                    label="both targets met")
    for n, (p, x, y) in enumerate(zip(points, xs, ys), start=1):  # numbered: the names are in the legend
        ax.scatter([x], [y], s=30, label=f"{n}: {p['setting']}")
        ax.annotate(str(n), (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.axhline(100 * targets[0], color="k", ls="--", lw=1, label=f"target: {100 * targets[0]:.0f}% walked")
    ax.axvline(100 * targets[1], color="k", ls=":", lw=1, label=f"target: mean compute {100 * targets[1]:.0f}%")
    ax.set_xlim(*x_lim)
    ax.set_ylim(*y_lim)
    ax.set_xlabel("mean compute / budget [%]")
    ax.set_ylabel(f"{FAMILY} windows walked [%]")
    ax.set_title("LG-RHP with the next-step check: episodes against compute")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    from tqdm import tqdm

    parser = argparse.ArgumentParser(prog="./lgrhp frontier", description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", type=Path, required=True,
                        help="an evaluation folder with the ground truth's CS2-any rows and window starts")
    parser.add_argument("--checkpoints", type=Path, required=True, help="the oracle (as ./lgrhp evaluate --checkpoints)")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--cs2-any", type=int, default=200, help="CS2-any seeds 0..N-1 (the test ones are used)")
    parser.add_argument("--limit", type=int, default=0, help="at most this many windows (0: all)")
    parser.add_argument("--max-cycles", type=int, default=28, help="as ./lgrhp evaluate's")
    parser.add_argument("--settings", nargs="+", choices=list(SETTINGS), default=list(SETTINGS),
                        help="; ".join(f"{key}: {label}" for key, (label, _) in SETTINGS.items()))
    args = parser.parse_args(argv)
    if not (args.base / "ground_truth").is_dir():
        raise SystemExit(f"frontier: {args.base} has no ground_truth/ (the window starts of an evaluation)")
    points = []
    windows = ["--cs2-any", str(args.cs2_any), "--limit", str(args.limit), "--max-cycles", str(args.max_cycles)]
    for key in tqdm(args.settings, desc="settings", unit="evaluation"):
        row = run_setting(key, args.base, args.out, args.checkpoints, windows)
        points.append(point(key, row, compute_by_kind(args.out / key, method_of(key))))
    text = format_table(points)
    patch = os.environ.get(PATCH_ENV) or None
    if patch:
        text += f"\n\nEvery run with `{PATCH_ENV}='{patch}'`."
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    command = "./lgrhp frontier " + " ".join(argv if argv is not None else sys.argv[1:])
    (args.out / "frontier.md").write_text(text + "\n")
    (args.out / "frontier.json").write_text(json.dumps({"command": command, PATCH_ENV: patch, "points": points},
                                                       indent=1) + "\n")
    plot(points, args.out / "frontier.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
