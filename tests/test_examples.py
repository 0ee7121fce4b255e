"""The examples in examples/ run as a user runs them (Crocoddyl's habit): a shell script that
scripts the graph, an rclpy node that subscribes to a running graph's plans, and a bag analysis
with the public mcap library, on the bag the script recorded."""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys

import pytest
from ros_helpers import REPO

EXAMPLES = REPO / "examples"


@pytest.fixture(scope="module")
def scripted_runs(tmp_path_factory):
    """examples/run_many.sh on two flat terrains, two steps each: (its output, its folder)."""
    out = tmp_path_factory.mktemp("run_many")
    proc = subprocess.run([str(EXAMPLES / "run_many.sh"), "flat", "0", "1"], capture_output=True, text=True,
                          timeout=900, env={**os.environ, "CYCLES": "2", "OUT": str(out)})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout, out


def test_run_many_collects_each_run_s_verdict(scripted_runs):
    text, out = scripted_runs
    rows = [line.split() for line in text.splitlines()[1:]]
    assert [r[0].split("_")[:2] for r in rows] == [["flat", "0"], ["flat", "1"]], text
    assert all(r[1:5] == ["succeeded", "2/2", "no", "2/2"] and r[5] == "0" for r in rows), text
    summaries = sorted(out.glob("*.json"))
    assert len(summaries) == 2 and all(json.loads(p.read_text())["verdict"] == "succeeded" for p in summaries)


def test_analyse_bag_tables_and_plots_a_recorded_run(scripted_runs, tmp_path):
    _, out = scripted_runs
    bag = sorted((out / "bags").iterdir())[0]
    proc = subprocess.run([sys.executable, str(EXAMPLES / "analyse_bag.py"), str(bag), "--csv", str(tmp_path / "c.csv"),
                           "--plot", str(tmp_path / "c.png")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    rows = [line.split() for line in proc.stdout.splitlines() if re.match(r"\s+\d+\s+ONLINE", line)]
    assert [int(r[0]) for r in rows] == [0, 1], proc.stdout
    assert all(0 < float(r[6]) < 30 for r in rows), "CoM tracking RMS [mm] while each step was tracked"
    assert (tmp_path / "c.png").stat().st_size > 10000 and len((tmp_path / "c.csv").read_text().splitlines()) == 3
    # a truncated bag (a killed recorder) is read up to where it ends, and the warning says so
    mcap = sorted(bag.glob("*.mcap"))[0]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(mcap.read_bytes()[: mcap.stat().st_size * 2 // 3])
    proc = subprocess.run([sys.executable, str(EXAMPLES / "analyse_bag.py"), str(cut), "--plot", str(tmp_path / "x.png")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "is truncated" in proc.stderr and " ONLINE " in proc.stdout, proc.stderr
    # a file that is no bag: named, exit 2
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a bag")
    proc = subprocess.run([sys.executable, str(EXAMPLES / "analyse_bag.py"), str(junk)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2 and f"{junk} is not an MCAP file" in proc.stderr, proc.stderr


def test_subscribe_plans_prints_a_running_graph_s_plans(tmp_path):
    from lgrhp_ros.env import DomainIdLease

    with DomainIdLease() as lease:  # a free domain id for the graph (released for ./lgrhp run to take it)
        domain_id = lease.domain_id
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    # the listener first: it hears the plans published after it joined
    listener = subprocess.Popen([sys.executable, "-u", str(EXAMPLES / "subscribe_plans.py"), "--domain-id",
                                 str(domain_id), "--count", "3"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, env=env, start_new_session=True)
    graph = None
    try:
        assert listener.stdout.readline().startswith(f"listening on ROS domain {domain_id}")
        # five cycles: the first plan can go out before discovery has matched the listener
        graph = subprocess.Popen([str(REPO / "lgrhp"), "run", "--family", "flat", "--cycles", "5", "--domain-id",
                                  str(domain_id), "--name", "walk", "--output-dir", str(tmp_path / "bags"),
                                  "--run-dir", str(tmp_path / "run")],
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
        graph_out, _ = graph.communicate(timeout=600)
        heard, _ = listener.communicate(timeout=30)  # it has its three plans by the end of the walk
    finally:
        for proc in (listener, graph):
            if proc is not None and proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
                proc.wait(timeout=60)
    assert graph.returncode == 0 and f"ROS domain id {domain_id}" in graph_out.splitlines()[0], graph_out
    assert listener.returncode == 0, heard
    plans = re.findall(r"plan   cycle (\d+): lgrhp, 1 step\(s\), starts at t = ([0-9.]+) s, (left|right) foot swings, "
                       r"lands at (left|right) \(", heard)
    cycles = [int(c) for c, *_ in plans]
    assert len(cycles) == 3 and cycles == list(range(cycles[0], cycles[0] + 3)) and cycles[0] <= 2, heard
    assert [float(t) for _, t, *_ in plans] == sorted(float(t) for _, t, *_ in plans)
    assert all(swing == lands for _, _, swing, lands in plans)
    assert re.search(r"report cycle \d: ONLINE, \w+, \d+ iterations, \d+% of its [0-9.]+ s budget", heard), heard
