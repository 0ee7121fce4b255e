"""A recorded run into a per-cycle table and one plot, reading the bag with the public `mcap`
library and its ROS 2 decoder (mcap-ros2-support) only: the message definitions are stored in
the bag, so no project code is needed to read it.

    .venv/bin/python examples/analyse_bag.py bags/runs/<run>            # or the .mcap file
    .venv/bin/python examples/analyse_bag.py BAG --csv cycles.csv --plot cycles.png

The table has one row per planned cycle: its status, compute time against its budget, the
solver's iterations, and the CoM tracking error while its step was executed (RMS and max).
"""
from __future__ import annotations

import argparse
import struct
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mcap.exceptions import McapError  # noqa: E402
from mcap.reader import NonSeekingReader, SeekingReader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402

STATUS = {0: "ONLINE", 1: "TIMEOUT", 2: "FAILED"}  # lgrhp_msgs/CycleReport's constants


def mcap_file(path: Path) -> Path:
    """The .mcap of a bag folder (or the file itself)."""
    if path.is_dir():
        files = sorted(path.glob("*.mcap"))
        if not files:
            raise FileNotFoundError(f"{path}: no .mcap file in this folder")
        return files[0]
    return path


MCAP_MAGIC = b"\x89MCAP0\r\n"  # an MCAP file starts and ends with it


class BagUnreadable(Exception):
    pass


def read(path: Path) -> tuple[list, list, str]:
    """(cycle reports, tracking samples (t, cycle, |CoM error| [m]), a note) decoded from the bag.
    A truncated file (a recorder that was killed) is read up to where it ends, and the note says so."""
    with open(path, "rb") as f:
        if f.read(8) != MCAP_MAGIC:
            raise BagUnreadable(f"{path} is not an MCAP file (it does not start with MCAP's magic bytes)")
        f.seek(-8, 2)
        truncated = f.read(8) != MCAP_MAGIC
        f.seek(0)
        # the whole file: the indexed reader; a truncated one has no index, read it front to back
        reader = (NonSeekingReader if truncated else SeekingReader)(f, decoder_factories=[DecoderFactory()])
        reports, tracking, note = [], [], ""
        try:
            # in file order (the recorder's receive order): sorting by log time would first read
            # everything, and a truncated file would give nothing
            for _, channel, _, msg in reader.iter_decoded_messages(
                    topics=["/lgrhp/cycle_report", "/lgrhp/tracking_error"], log_time_order=False):
                if channel.topic == "/lgrhp/cycle_report":
                    reports.append(msg)
                else:
                    e = msg.com_pos_err_w
                    t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
                    tracking.append((t, msg.cycle, float(np.linalg.norm([e.x, e.y, e.z]))))
        except (McapError, EOFError, struct.error) as exc:
            if not truncated:
                raise
            note = f"{path} is truncated ({type(exc).__name__} where it ends): the table has what was recorded before"
        else:
            if truncated:
                note = f"{path} is truncated (no MCAP footer): the table has what was recorded"
    return reports, tracking, note


def cycle_table(reports: list, tracking: list) -> np.ndarray:
    """A structured array, one row per cycle report."""
    samples = np.array(tracking, dtype=float).reshape(-1, 3)
    rows = []
    for r in reports:
        err = samples[samples[:, 1] == r.cycle, 2]  # the samples while this cycle's plan was tracked
        rows.append((r.cycle, STATUS.get(r.status, str(r.status)), r.time_budget_s, r.total_time_s,
                     r.iterations, err.size, np.sqrt(np.mean(err**2)) if err.size else np.nan,
                     err.max() if err.size else np.nan))
    return np.array(rows, dtype=[("cycle", int), ("status", "U8"), ("budget_s", float), ("compute_s", float),
                                 ("iterations", int), ("samples", int), ("com_err_rms_m", float),
                                 ("com_err_max_m", float)])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", type=Path, help="bag folder or .mcap file")
    parser.add_argument("--csv", type=Path, help="write the table here too")
    parser.add_argument("--plot", type=Path, help="the plot (default: <bag>_cycles.png beside the bag)")
    args = parser.parse_args()
    try:
        path = mcap_file(args.bag)
        reports, tracking, note = read(path)
    except (OSError, BagUnreadable, McapError, EOFError, struct.error, ValueError) as exc:  # missing, unreadable
        print(f"analyse_bag.py: cannot read the bag {args.bag}: {exc}", file=sys.stderr)
        return 2
    if note:
        print(f"analyse_bag.py: warning: {note}", file=sys.stderr)
    if not reports:
        print(f"analyse_bag.py: {path} has no cycle reports (/lgrhp/cycle_report)", file=sys.stderr)
        return 2
    table = cycle_table(reports, tracking)

    print(f"{'cycle':>5} {'status':>8} {'budget [s]':>10} {'compute [s]':>11} {'share':>6} {'iter':>5} "
          f"{'CoM err RMS [mm]':>16} {'max [mm]':>8}")
    for row in table:
        print(f"{row['cycle']:5d} {row['status']:>8} {row['budget_s']:10.3f} {row['compute_s']:11.3f} "
              f"{100 * row['compute_s'] / row['budget_s']:5.1f}% {row['iterations']:5d} "
              f"{1000 * row['com_err_rms_m']:16.1f} {1000 * row['com_err_max_m']:8.1f}")
    if args.csv:
        np.savetxt(args.csv, table, delimiter=",", fmt="%s", header=",".join(table.dtype.names), comments="")

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    top.bar(table["cycle"], table["budget_s"], color="0.85", label="budget")
    top.bar(table["cycle"], table["compute_s"], color="tab:blue", label="compute (oracle + TO)")
    top.set_ylabel("time [s]")
    top.legend(loc="upper left", ncols=2)
    top.set_ylim(0, 1.3 * table["budget_s"].max())
    bottom.plot(table["cycle"], 1000 * table["com_err_rms_m"], "o-", label="RMS")
    bottom.plot(table["cycle"], 1000 * table["com_err_max_m"], "s--", label="max")
    bottom.set_xlabel("cycle")
    bottom.set_ylabel("CoM tracking error [mm]")
    bottom.legend()
    fig.suptitle(path.name)
    fig.tight_layout()
    plot = args.plot or path.parent.with_name(path.parent.name + "_cycles.png")
    fig.savefig(plot, dpi=100)
    print(f"plot: {plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
