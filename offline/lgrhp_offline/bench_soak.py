"""Soak (``./lgrhp bench soak``): one graph, many episodes, memory and file descriptors watched.

The terrain node publishes a new terrain (CS1, seeds 0, 1, ...) after each episode's last
cycle report; the planner (LG-RHP, open loop, ``--no-sim`` as in ``./lgrhp run``) plans every
new terrain, the oracle answers, the recorder writes every episode into one bag. Each node's
resident memory (VmRSS) and open file descriptors are sampled every 0.25 s and tabulated at
episodes 1, 10, 50 and the last; a node is flat when its memory over the second half of the
episodes (50 to 100) stays within 5%. The planner's memory steps up once, at the first FAILED
cycle (Ipopt's 200 iterations need a larger workspace, which the allocator keeps), then stays.
Results: ``benchmarks/soak.{md,json,png}``.

``--sim``: the same with the whole closed-loop graph (MuJoCo Talos, the controller, synchronized):
the terrain node publishes the next terrain when the controller announces "episode done", the
simulator rebuilds its world with the robot on the new start footholds (its clock goes on), and
the controller starts the next episode once the robot stands there.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from lgrhp_offline.paths import BENCHMARK_DIR, REPO
from lgrhp_offline.results import publish

OPEN_LOOP_NODES = ("recorder", "terrain", "planner", "oracle")
NODES = (*OPEN_LOOP_NODES, "sim", "controller")
FLAT_TOLERANCE = 0.05
SAMPLE_PERIOD_S = 0.25


def node_commands(bag_dir: Path, episodes: int, cycles: int, with_sim: bool = False) -> dict[str, str]:
    from lgrhp_ros.launch import ros_args

    bin_dir = Path(sys.prefix) / "bin"
    if with_sim:
        sim_time = {"use_sim_time": "true"}
        return {
            "recorder": f"{bin_dir / 'lgrhp-recorder'} {ros_args({'output_dir': bag_dir, 'bag_name': 'soak'})}",
            "terrain": f"{bin_dir / 'lgrhp-terrain'} " + ros_args({"family": "CS1", "seed": 0, "episodes": episodes,
                                                                   "advance_on": "walked", **sim_time}),
            "planner": f"{bin_dir / 'lgrhp-planner'} " + ros_args({"method": "lgrhp", "loop": "closed",
                                                                   "wait_for_subscribers_s": 10.0, **sim_time}),
            "oracle": f"{bin_dir / 'lgrhp-oracle'} {ros_args(sim_time)}",
            "sim": f"{bin_dir / 'lgrhp-sim'} {ros_args({'mode': 'synchronized', 'wait_for_recorder_s': 20.0})}",
            "controller": f"{bin_dir / 'lgrhp-controller'} " + ros_args({"mode": "synchronized", "expected_cycles": cycles,
                                                                         "episodes": episodes}),
        }
    return {
        "recorder": f"{bin_dir / 'lgrhp-recorder'} {ros_args({'output_dir': bag_dir, 'bag_name': 'soak'})}",
        "terrain": f"{bin_dir / 'lgrhp-terrain'} "
                   + ros_args({"family": "CS1", "seed": 0, "episodes": episodes, "episode_cycles": cycles}),
        "planner": f"{bin_dir / 'lgrhp-planner'} " + ros_args({"method": "lgrhp", "loop": "open", "max_cycles": cycles,
                                                               "exit_when_done": "false", "wait_for_subscribers_s": 10.0}),
        "oracle": f"{bin_dir / 'lgrhp-oracle'}",
    }


def sample(pid: int) -> tuple[float, int]:
    """(resident memory [MB], open file descriptors) of a process."""
    status = Path(f"/proc/{pid}/status").read_text()
    rss_kb = next(int(line.split()[1]) for line in status.splitlines() if line.startswith("VmRSS:"))
    return rss_kb / 1024.0, len(os.listdir(f"/proc/{pid}/fd"))


def node_pids(launcher_pid: int) -> dict[str, int]:
    """The launcher's children by node name (their command line names the node's program)."""
    out = {}
    children = Path(f"/proc/{launcher_pid}/task/{launcher_pid}/children")
    for pid in (children.read_text().split() if children.exists() else []):
        try:
            argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        for node in NODES:
            if any(Path(a.decode(errors="replace")).name == f"lgrhp-{node}" for a in argv[:2]):
                out[node] = int(pid)
    return out


def _stopping(logs: Path) -> bool:
    """The graph is ending: the last episode is over (the terrain node's word without a robot,
    the controller's with one)."""
    def text(name: str) -> str:
        path = logs / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""
    return "episodes is done" in text("terrain") or "[controller]: done" in text("controller")


def episodes_published(log: Path) -> int:
    return log.read_text(errors="replace").count("published terrain") if log.exists() else 0


def run_soak(episodes: int, cycles: int, work: Path, with_sim: bool = False) -> dict:
    from tqdm import tqdm

    from lgrhp_ros.env import DomainIdLease, ros_environment

    run_dir, bag_dir = work / "run", work / "bags"
    nodes = node_commands(bag_dir, episodes, cycles, with_sim)
    samples: list[dict] = []
    with DomainIdLease() as lease:
        env = ros_environment(lease.domain_id, run_dir / "logs")
        cmd = [str(REPO / "ros_ws" / "launch_graph.sh"), "--run-dir", str(run_dir), "--domain-id", str(lease.domain_id),
               *[f"{k}={v}" for k, v in nodes.items()]]
        log = open(work / "launcher.log", "wb")
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        t0 = time.monotonic()
        with tqdm(total=episodes, desc="soak episodes", unit="episode") as bar:
            while proc.poll() is None:
                time.sleep(SAMPLE_PERIOD_S)
                terrain_log = run_dir / "logs" / "terrain.log"
                episode = episodes_published(terrain_log)
                bar.update(episode - bar.n)
                if _stopping(run_dir / "logs"):
                    continue  # the graph is stopping: not a sample of a running node
                row = {"t_s": time.monotonic() - t0, "episode": episode}
                for name, pid in node_pids(proc.pid).items():
                    try:
                        row[name] = sample(pid)
                    except (OSError, StopIteration):
                        pass
                samples.append(row)
        code = proc.wait()
    return {"exit": code, "samples": samples, "wall_s": time.monotonic() - t0, "bag": bag_dir / "soak",
            "launcher_log": (work / "launcher.log").read_text(errors="replace")}


def at_episode(samples: list[dict], episode: int, node: str) -> tuple[float, int] | None:
    """The last sample of ``node`` taken while ``episode`` was the current one."""
    rows = [r for r in samples if r["episode"] == episode and node in r]
    return tuple(rows[-1][node]) if rows else None


def summarize(result: dict, episodes: int, cycles: int, nodes: tuple = OPEN_LOOP_NODES) -> dict:
    from lgrhp_bags.reader import bag_info
    from lgrhp_offline.analysis import cycle_reports

    info = bag_info(result["bag"])
    reports = cycle_reports(result["bag"])
    marks = sorted({1, min(10, episodes), min(50, episodes), episodes})
    table = {node: {str(e): at_episode(result["samples"], e, node) for e in marks} for node in nodes}
    flat = {}
    for node, rows in table.items():
        base, last = at_episode(result["samples"], max(1, episodes // 2), node), rows.get(str(episodes))
        flat[node] = bool(base and last and abs(last[0] - base[0]) <= FLAT_TOLERANCE * base[0] and last[1] <= base[1])
    series = {node: [at_episode(result["samples"], e, node) for e in range(1, episodes + 1)] for node in nodes}
    failed_episodes = sorted({i + 1 for i, r in enumerate(_episode_of_reports(reports, cycles)) if r})
    return {"episodes": episodes, "cycles_per_episode": cycles, "exit": result["exit"], "wall_s": round(result["wall_s"], 1),
            "series_mb_and_fds": series, "episodes_with_a_failed_cycle": failed_episodes,
            "bag_truncated": info.truncated, "terrains_recorded": info.topics["/lgrhp/terrain"].count,
            "cycle_reports": len(reports), "failed_cycles": sum(r.status == 2 for r in reports),
            "closed_loop": _closed_loop_counts(result["bag"]) if "sim" in nodes else None,
            "memory_mb_and_fds": table, "flat_within_5_percent": flat}


def _closed_loop_counts(bag: Path) -> dict:
    """Steps executed, fallbacks and episodes ended, from the controller's step starts."""
    from lgrhp_core.cycle import EPISODE_DONE, EXECUTING, FALLBACK
    from lgrhp_offline.analysis import step_starts

    starts = step_starts(bag)
    return {"steps_executed": sum(s.mode == EXECUTING for s in starts), "fallbacks": sum(s.mode == FALLBACK for s in starts),
            "episodes_done_announced": sum(s.reason == EPISODE_DONE for s in starts)}


def _episode_of_reports(reports: list, cycles: int) -> list[bool]:
    """Per episode (in the order recorded): whether it had a FAILED cycle. An episode ends at
    its last cycle or at a FAILED one (the terrain node's rule)."""
    out, failed = [], False
    for r in reports:
        failed = failed or r.status == 2
        if r.cycle >= cycles - 1 or r.status == 2:
            out.append(failed)
            failed = False
    return out


def plot(summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    for node, rows in summary["series_mb_and_fds"].items():
        xs = [i + 1 for i, v in enumerate(rows) if v]
        ax.plot(xs, [rows[x - 1][0] for x in xs], label=node)
    for e in summary["episodes_with_a_failed_cycle"]:
        ax.axvline(e, color="r", lw=0.6, ls=":")
    ax.set_xlabel("episode (dotted: an episode with a FAILED cycle)")
    ax.set_ylabel("resident memory [MB]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def format_summary(s: dict, command: str) -> str:
    marks = list(next(iter(s["memory_mb_and_fds"].values())))
    loop = s.get("closed_loop")
    kind = ("LG-RHP through MuJoCo Talos and the controller, synchronized" if loop else "LG-RHP, open loop")
    lines = [f"`{command}`", "",
             f"{s['episodes']} episodes of {s['cycles_per_episode']} cycles (CS1 seeds 0..{s['episodes'] - 1}, "
             f"{kind}) "
             f"in one graph, {s['wall_s']:.0f} s; launcher exit {s['exit']}; one bag: {s['terrains_recorded']} terrains, "
             f"{s['cycle_reports']} cycle reports ({s['failed_cycles']} FAILED), "
             f"{'TRUNCATED' if s['bag_truncated'] else 'complete'}"
             + (f"; {loop['steps_executed']} steps executed, {loop['fallbacks']} fallbacks, "
                f"{loop['episodes_done_announced']} episode ends announced" if loop else "") + ".", "",
             "| node | " + " | ".join(f"episode {e}: RSS / fds" for e in marks) + " | flat over the second half (within 5%) |",
             "| --- | " + " | ".join("---" for _ in marks) + " | --- |"]
    for node, rows in s["memory_mb_and_fds"].items():
        cells = [f"{v[0]:.0f} MB / {v[1]}" if v else "-" for v in rows.values()]
        lines.append(f"| {node} | " + " | ".join(cells) + f" | {'yes' if s['flat_within_5_percent'][node] else 'NO'} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="./lgrhp bench soak", description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--cycles", type=int, default=4, help="cycles per episode")
    parser.add_argument("--sim", action="store_true", help="the closed loop with MuJoCo Talos and the controller")
    parser.add_argument("--out", type=Path, default=BENCHMARK_DIR)
    args = parser.parse_args(argv)
    nodes, stem = (NODES, "soak_sim") if args.sim else (OPEN_LOOP_NODES, "soak")
    command = "./lgrhp bench soak" + (f" {' '.join(argv)}" if argv else "")
    with tempfile.TemporaryDirectory(prefix="lgrhp-soak-") as tmp:
        result = run_soak(args.episodes, args.cycles, Path(tmp), with_sim=args.sim)
        summary = summarize(result, args.episodes, args.cycles, nodes)
    text = format_summary(summary, command)
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"{stem}.json").write_text(json.dumps(summary, indent=1) + "\n")
    (args.out / f"{stem}.md").write_text(text)
    plot(summary, args.out / f"{stem}.png")
    publish(stem.replace("_", "-"), text, command, args.out)
    ok = summary["exit"] == 0 and all(summary["flat_within_5_percent"].values()) and not summary["bag_truncated"]
    return 0 if ok else 1
