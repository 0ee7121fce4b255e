"""The simulator <-> controller messages alone (``./lgrhp bench messaging``): CPU and wall time
of one control period's exchange, typed rclpy messages against the byte codec.

Two processes on one DDS domain (loopback, a leased domain id), the graph's QoS and the lean
executor: a "simulator" publishes a RobotState of Talos's 32 joints, a "controller" answers each
with a JointCommand, the simulator sends the next state when the command arrives, and so on for
``--rounds`` round trips (after ``--warmup``). Either both sides build and read typed messages
(array('d') fields, as the nodes did) or both use :class:`lgrhp_ros.wire.FixedLayout` on raw
subscriptions (as the nodes do). Each process measures its own CPU time (all its threads, the
middleware's included) over the timed round trips; the simulator measures the wall time. The
modes alternate ``--pairs`` times, so that a change in the machine's speed shows in both. No
computing happens in the loop: this is the messaging's share of a tick.

Results: ``benchmarks/messaging.{md,json}``.
"""
from __future__ import annotations

import argparse
import array
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from lgrhp_offline.paths import BENCHMARK_DIR
from lgrhp_offline.results import write_table

STATE_TOPIC, COMMAND_TOPIC = "/lgrhp_bench/robot_state", "/lgrhp_bench/joint_command"
MODES = ("typed", "bytes")


def _cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def run_side(role: str, mode: str, rounds: int, warmup: int) -> dict:
    """One process's side of the exchange; returns its measurements."""
    import rclpy
    from rclpy.node import Node
    from rclpy.serialization import deserialize_message

    from lgrhp_core.talos import load_talos
    from lgrhp_msgs.msg import JointCommand, RobotState
    from lgrhp_ros import topics
    from lgrhp_ros.executor import LeanExecutor, lean_node_options
    from lgrhp_ros.wire import COMMAND_FIELDS, STATE_FIELDS, joint_command_layout, robot_state_layout

    model = load_talos().model
    names = [model.names[i] for i in range(2, model.njoints)]
    rng = np.random.default_rng(0)
    x = rng.normal(size=len(names))
    # as the nodes: the controller sends with its (here zero) gains fixed, the simulator reads all five arrays
    state_layout = robot_state_layout(names)
    sent_layout = joint_command_layout(names, kp=np.zeros(len(names)), kd=np.zeros(len(names)))
    read_layout = joint_command_layout(names)
    # the typed side's messages: the same templates, as messages
    state = deserialize_message(bytes(state_layout.template), RobotState)
    command = deserialize_message(bytes(sent_layout.template), JointCommand)
    raw = mode == "bytes"
    rclpy.init()
    node = Node(f"bench_{role}", **lean_node_options())
    qos = topics.stream_qos()
    count, marks = [0], {}
    total = warmup + rounds

    def mark(i: int) -> None:
        if i == warmup:
            marks["start"] = (time.perf_counter(), _cpu_s())
        elif i == total:
            marks["end"] = (time.perf_counter(), _cpu_s())

    if role == "sim":
        pub = node.create_publisher(RobotState, STATE_TOPIC, qos)
        q, v = np.concatenate((x[:7], x)), np.concatenate((x[:6], x))

        def send() -> None:
            if raw:
                pub.publish(state_layout.encode(1, count[0], dict(zip(STATE_FIELDS, (q[7:], v[6:], x, q[:7], v[:6])))))
            else:
                for field, values in zip(STATE_FIELDS, (q[7:], v[6:], x, q[:7], v[:6])):
                    setattr(state, field, array.array("d", values.tobytes()))
                state.header.stamp.nanosec = count[0]
                pub.publish(state)

        def on_command(msg) -> None:
            if raw:
                arrays = read_layout.decode(msg)[2]
                np.array([arrays[f] for f in COMMAND_FIELDS])
            else:
                np.array([np.asarray(getattr(msg, f)) for f in ("effort_ff", "position", "velocity", "kp", "kd")])
            count[0] += 1
            mark(count[0])
            if count[0] < total:
                send()

        node.create_subscription(JointCommand, COMMAND_TOPIC, on_command, qos, raw=raw)
        executor = LeanExecutor(node)
        deadline = time.monotonic() + 60
        while pub.get_subscription_count() < 1 or node.count_publishers(COMMAND_TOPIC) < 1:
            executor.spin_once(0.05)
            if time.monotonic() > deadline:
                raise RuntimeError("the controller side did not appear within 60 s")
        time.sleep(0.5)
        send()
    else:
        pub = node.create_publisher(JointCommand, COMMAND_TOPIC, qos)

        def on_state(msg) -> None:
            if raw:
                sec, nanosec, a = state_layout.decode(msg)
                np.concatenate((a["base_pose"], a["joint_position"]))
                pub.publish(sent_layout.encode(sec, nanosec, dict(zip(sent_layout.fields, (x, x, x)))))
            else:
                np.concatenate((np.asarray(msg.base_pose), np.asarray(msg.joint_position)))
                for field in sent_layout.fields:
                    setattr(command, field, array.array("d", x.tobytes()))
                command.header.stamp = msg.header.stamp
                pub.publish(command)
            count[0] += 1
            mark(count[0])

        node.create_subscription(RobotState, STATE_TOPIC, on_state, qos, raw=raw)
        executor = LeanExecutor(node)
    deadline = time.monotonic() + 120
    while "end" not in marks and time.monotonic() < deadline:
        executor.spin_once(0.05)
    if "end" not in marks:
        raise RuntimeError(f"{role}: {count[0]} of {total} round trips within the time limit")
    (w0, c0), (w1, c1) = marks["start"], marks["end"]
    if role == "controller":  # its last command must reach the simulator before the writer goes
        linger_until = time.monotonic() + 2.0
        while node.count_subscribers(COMMAND_TOPIC) and time.monotonic() < linger_until:
            executor.spin_once(0.05)
    node.destroy_node()
    rclpy.shutdown()
    return {"role": role, "mode": mode, "rounds": rounds, "cpu_us": 1e6 * (c1 - c0) / rounds,
            "wall_us": 1e6 * (w1 - w0) / rounds}


def run_pair(mode: str, rounds: int, warmup: int) -> dict:
    """Both sides in their own processes on a leased domain; their measurements."""
    from lgrhp_ros.env import DomainIdLease, clean_shared_memory, ros_environment

    with DomainIdLease() as lease:
        env = ros_environment(lease.domain_id, tempfile.gettempdir())
        cmd = [sys.executable, "-P", "-m", "lgrhp_offline.bench_messaging", "--side", "{}", "--mode", mode,
               "--rounds", str(rounds), "--warmup", str(warmup)]
        sides = {role: subprocess.Popen([c.format(role) for c in cmd], env=env, stdout=subprocess.PIPE, text=True)
                 for role in ("controller", "sim")}
        try:
            out = {role: proc.communicate(timeout=300)[0] for role, proc in sides.items()}
        finally:
            for proc in sides.values():
                if proc.poll() is None:
                    proc.kill()
        clean_shared_memory()
    codes = {role: proc.returncode for role, proc in sides.items()}
    if any(codes.values()):
        raise RuntimeError(f"a side failed: exit codes {codes}")
    results = {role: json.loads(text.strip().splitlines()[-1]) for role, text in out.items()}
    return {"mode": mode, "sim_cpu_us": results["sim"]["cpu_us"], "controller_cpu_us": results["controller"]["cpu_us"],
            "wall_us": results["sim"]["wall_us"]}


def main(argv: list[str] | None = None) -> int:
    from tqdm import tqdm

    from lgrhp_offline.bench_controller import python_loop_s

    parser = argparse.ArgumentParser(prog="./lgrhp bench messaging", description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=4000)
    parser.add_argument("--warmup", type=int, default=200)
    parser.add_argument("--pairs", type=int, default=3, help="typed / bytes alternations")
    parser.add_argument("--side", choices=["sim", "controller"], help=argparse.SUPPRESS)
    parser.add_argument("--mode", choices=MODES, help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, default=BENCHMARK_DIR)
    args = parser.parse_args(argv)
    if args.side:  # one side of a pair, started by run_pair
        print(json.dumps(run_side(args.side, args.mode, args.rounds, args.warmup)), flush=True)
        return 0
    loop_s = python_loop_s()
    rows = [run_pair(mode, args.rounds, args.warmup)
            for _ in tqdm(range(args.pairs), desc="pairs", unit="pair") for mode in MODES]
    lines = ["# Simulator <-> controller messaging, one control period's exchange", "",
             f"Machine: 10^7 pure-Python additions in {loop_s:.2f} s (best of 3). {args.rounds} round trips per run, "
             "the modes alternating.", "",
             "| run | mode | CPU, simulator side | CPU, controller side | CPU, both | wall per round trip |",
             "| --- | --- | --- | --- | --- | --- |"]
    lines += [f"| {i // 2 + 1} | {r['mode']} | {r['sim_cpu_us']:.0f} us | {r['controller_cpu_us']:.0f} us | "
              f"{r['sim_cpu_us'] + r['controller_cpu_us']:.0f} us | {r['wall_us']:.0f} us |" for i, r in enumerate(rows)]
    for mode in MODES:
        both = [r["sim_cpu_us"] + r["controller_cpu_us"] for r in rows if r["mode"] == mode]
        lines.append(f"| median | {mode} | | | {np.median(both):.0f} us | "
                     f"{np.median([r['wall_us'] for r in rows if r['mode'] == mode]):.0f} us |")
    table = "\n".join(lines)
    command = " ".join(["./lgrhp bench messaging", *(argv or [])])
    write_table("messaging", table, command, args.out, {"python_loop_s": loop_s, "rounds": args.rounds, "runs": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
