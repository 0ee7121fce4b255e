"""Bag tools on big bags (``./lgrhp bench bags``): ``bag info`` and ``bag play`` against bag size.

Bags of ``--sizes-mb`` (default 100 and 1024 MB) are written with :class:`lgrhp_bags.writer.BagWriter`
into a scratch folder: /lgrhp/robot_state messages as the simulator sends them (500 per simulated
second, joint arrays of random values, so that zstd cannot shrink them). For each:

- ``bag info`` from the MCAP summary (a closed bag), and by reading every record (``scan``), and on
  a copy cut 1 MB short of its end (no summary: the truncated-bag fallback);
- ``bag play``: the player node (``lgrhp-bag-player``, rate ``--play-rate``) on loopback DDS for
  ``--play-seconds``, its resident memory sampled every 0.25 s: the streaming player's memory
  does not grow with the bag.

Results: ``benchmarks/bags.{md,json}`` and the section of ``docs/results.md``.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from lgrhp_offline.paths import BENCHMARK_DIR
from lgrhp_offline.results import publish


def write_bag(folder: Path, size_mb: float, seed: int = 0) -> dict:
    """A bag of about ``size_mb`` (on disk, compressed) of robot states; returns {"messages", "mb", "write_s"}."""
    from rclpy.serialization import serialize_message
    from tqdm import tqdm

    from lgrhp_bags.writer import BagWriter
    from lgrhp_core.talos import load_talos
    from lgrhp_msgs.msg import RobotState
    from lgrhp_ros import topics

    names = list(load_talos().model.names[2:])
    rng = np.random.default_rng(seed)
    msg = RobotState(joint_names=names)
    msg.header.frame_id = "world"
    writer = BagWriter(folder, chunk_size_bytes=1024 * 1024)
    writer.add_topic(topics.ROBOT_STATE, "lgrhp_msgs/msg/RobotState")
    target = size_mb * 1024 * 1024
    written, count, t0 = 0, 0, time.perf_counter()
    with tqdm(total=int(target), unit="B", unit_scale=True, desc=f"writing {folder.name}") as bar:
        while written < target:
            t_ns = count * 2_000_000  # every 2 ms
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
            n = len(names)
            msg.joint_position, msg.joint_velocity, msg.joint_effort = (rng.standard_normal(n).tolist() for _ in range(3))
            msg.base_pose = rng.standard_normal(7).tolist()
            msg.base_twist = rng.standard_normal(6).tolist()
            writer.write(topics.ROBOT_STATE, serialize_message(msg), log_time_ns=t_ns)
            count += 1
            if count % 2000 == 0:  # the file's size on disk, compressed
                size = writer.mcap_path.stat().st_size
                bar.update(size - written)
                written = size
    writer.close()
    mcap = next(folder.glob("*.mcap"))
    return {"messages": count, "mb": mcap.stat().st_size / 2**20, "write_s": time.perf_counter() - t0}


def time_info(path: Path, scan: bool = False) -> tuple[float, object]:
    from lgrhp_bags.reader import bag_info

    t0 = time.perf_counter()
    info = bag_info(path, scan=scan)
    return time.perf_counter() - t0, info


def truncated_copy(folder: Path, out: Path, cut_bytes: int = 2**20) -> Path:
    mcap = next(folder.glob("*.mcap"))
    out.mkdir(parents=True, exist_ok=True)
    target = out / mcap.name
    with open(mcap, "rb") as src, open(target, "wb") as dst:
        remaining = mcap.stat().st_size - cut_bytes
        while remaining > 0:
            block = src.read(min(remaining, 16 * 2**20))
            dst.write(block)
            remaining -= len(block)
    return target


def player_memory(bag: Path, rate: float, seconds: float, log_dir: Path) -> dict:
    """The player's resident memory [MB] over ``seconds`` of playing ``bag`` at ``rate``."""
    from lgrhp_offline.bench_soak import sample
    from lgrhp_ros.env import DomainIdLease, ros_environment
    from lgrhp_ros.launch import ros_args

    with DomainIdLease() as lease:
        env = ros_environment(lease.domain_id, log_dir)
        cmd = [str(Path(sys.prefix) / "bin" / "lgrhp-bag-player"),
               *ros_args({"bag": bag, "rate": rate, "start_delay_s": 0.0}).split()]
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        rss = []
        try:
            end = time.monotonic() + seconds
            while time.monotonic() < end and proc.poll() is None:
                try:
                    rss.append(sample(proc.pid)[0])
                except (OSError, StopIteration):
                    break
                time.sleep(0.25)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, 2)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, 9)
    settled = rss[len(rss) // 4:] or rss  # after start-up (imports, DDS discovery)
    nan = float("nan")
    return {"rss_settled_mb": float(np.median(settled)) if settled else nan, "rss_max_mb": max(rss) if rss else nan,
            "rss_last_mb": rss[-1] if rss else nan, "samples": len(rss)}


def format_table(rows: list[dict], args) -> str:
    lines = ["# Bag tools against bag size", "",
             f"Robot-state bags written by `BagWriter` (random joint values, zstd chunks of 1 MB); `bag play` at rate "
             f"{args.play_rate:g} for {args.play_seconds:g} s.", "",
             "| bag | messages | write | `bag info` (summary) | `bag info` (scan every record) | truncated copy (fallback scan) "
             "| `bag play` memory: median / last / max |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['mb']:.0f} MB | {r['messages']} | {r['write_s']:.0f} s | {r['info_summary_s'] * 1000:.1f} ms | "
                     f"{r['info_scan_s']:.1f} s | {r['info_truncated_s']:.1f} s ({r['truncated_messages']} messages) | "
                     f"{r['play']['rss_settled_mb']:.0f} / {r['play']['rss_last_mb']:.0f} / {r['play']['rss_max_mb']:.0f} MB |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="./lgrhp bench bags", description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes-mb", type=float, nargs="+", default=[100.0, 1024.0])
    parser.add_argument("--play-rate", type=float, default=20.0)
    parser.add_argument("--play-seconds", type=float, default=20.0)
    parser.add_argument("--work", type=Path, default=None, help="scratch folder (default: a temporary one, removed)")
    parser.add_argument("--out", type=Path, default=BENCHMARK_DIR)
    args = parser.parse_args(argv)
    work = args.work or Path(tempfile.mkdtemp(prefix="lgrhp-bench-bags-"))
    rows = []
    try:
        for size in args.sizes_mb:
            folder = work / f"bag_{int(size)}mb"
            if folder.exists():
                shutil.rmtree(folder)
            row = write_bag(folder, size)
            row["info_summary_s"], info = time_info(folder)
            assert info.message_count == row["messages"] and not info.truncated
            row["info_scan_s"], _ = time_info(folder, scan=True)
            cut = truncated_copy(folder, work / f"cut_{int(size)}mb")
            row["info_truncated_s"], cut_info = time_info(cut)
            assert cut_info.truncated
            row["truncated_messages"] = cut_info.message_count
            row["play"] = player_memory(folder, args.play_rate, args.play_seconds, work / "logs")
            rows.append(row)
            shutil.rmtree(cut.parent)
            print(f"{row['mb']:.0f} MB: info {row['info_summary_s'] * 1000:.1f} ms (summary), "
                  f"{row['info_scan_s']:.1f} s (scan); play RSS {row['play']}", flush=True)
            shutil.rmtree(folder)
    finally:
        if args.work is None:
            shutil.rmtree(work, ignore_errors=True)
    table = format_table(rows, args)
    print(table)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bags.md").write_text(table + "\n")
    (args.out / "bags.json").write_text(json.dumps({"command": "./lgrhp bench bags " + " ".join(argv or []),
                                                    "rows": rows}, indent=1) + "\n")
    publish("bags", table, "./lgrhp bench bags " + " ".join(argv or []), args.out)
    return 0
