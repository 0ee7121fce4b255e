"""Faults in a running graph, as a user meets them: every node killed in turn (and the launcher
itself) at a random moment of a walk, and a planner or oracle restarted during a run.

After a kill: no process of the run is left, the run names the node and exits non-zero, the bag
reads back (complete, or TRUNCATED with every complete chunk when the recorder itself was
killed), and every node the launcher stopped exited with status 0 and no crash in its log."""
from __future__ import annotations

import os
import random
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
from ros_helpers import REPO, venv_script, wait_for

NODES = ("recorder", "terrain", "planner", "oracle", "sim", "controller", "scene")
#: the launcher's line for each node it stopped (ros_ws/launch_graph.sh)
STOPPED = re.compile(r"\[launch_graph\] stopped (\w+): exit status (\d+)")


def marker_pids(marker: str) -> dict[int, str]:
    """{pid: command line} of the processes whose environment holds ``marker`` (this run's)."""
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if marker.encode() in (entry / "environ").read_bytes():
                found[int(entry.name)] = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
    return found


def node_pid(marker: str, node: str) -> int | None:
    """The process running ``node``'s program (its interpreter's first argument is the script)."""
    script = "launch_graph.sh" if node == "launcher" else f"lgrhp-{node}"
    for pid, cmd in marker_pids(marker).items():
        argv = cmd.split()
        if any(Path(a).name == script for a in argv[:2]):
            return pid
    return None


@pytest.fixture
def run_marker():
    """A marker in the run's environment; whatever carries it is killed at teardown."""
    marker = f"LGRHP_FAULT_TEST_{os.getpid()}_{time.monotonic_ns()}"
    yield marker
    for pid in marker_pids(marker):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def start_run(tmp_path: Path, marker: str, *extra: str) -> subprocess.Popen:
    args = [str(REPO / "lgrhp"), "run", "--family", "flat", "--method", "lgrhp", "--name", "walk", "--cycles", "6",
            "--output-dir", str(tmp_path / "bags"), "--run-dir", str(tmp_path / "run"), *extra]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
                            env=dict(os.environ, LGRHP_TEST_MARKER=marker))


def walking(tmp_path: Path) -> bool:
    """The first plan was published (the planner's log says so)."""
    log = tmp_path / "run" / "logs" / "planner.log"
    return log.exists() and "cycle 0:" in log.read_text(errors="replace")


def left_over(marker: str, logs: Path) -> str:
    """The processes of the run still alive, each with the tail of its node's log."""
    lines = []
    for pid, cmd in marker_pids(marker).items():
        lines.append(f"{pid}: {cmd}")
        for node in NODES:
            if f"lgrhp-{node}" in cmd and (logs / f"{node}.log").exists():
                lines += ["    " + line for line in (logs / f"{node}.log").read_text(errors="replace").splitlines()[-15:]]
    return "\n".join(lines)


def crash_lines(log: Path) -> list[str]:
    text = log.read_text(errors="replace") if log.exists() else ""
    return [line for line in text.splitlines() if re.search(r"Segmentation fault|core dumped|Traceback|Fatal Python", line)]


@pytest.mark.parametrize("victim", [*NODES, "launcher"])
def test_killing_a_node_stops_the_graph_cleanly(victim, tmp_path, run_marker):
    from lgrhp_bags.reader import bag_info

    proc = start_run(tmp_path, run_marker)
    try:
        wait_for(lambda: walking(tmp_path) or proc.poll() is not None, 240, what="the walk to start")
        assert proc.poll() is None, proc.communicate()[0]
        delay = random.Random(f"{victim}").uniform(0.5, 4.0)  # a moment of the walk, reproducible
        time.sleep(delay)
        pid = node_pid(run_marker, victim)
        assert pid is not None, f"no {victim} process: {marker_pids(run_marker)}"
        os.kill(pid, signal.SIGKILL)
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    # nothing of the run is left, the launcher's death included
    logs = tmp_path / "run" / "logs"
    wait_for(lambda: not marker_pids(run_marker), 20,
             what=lambda: f"every process of the run to exit: {left_over(run_marker, logs)}")
    assert proc.returncode != 0, out
    assert "run FAILED" in out, out
    if victim == "launcher":
        assert "exit status -9" in out or "status 137" in out, out
    else:
        assert f"node '{victim}' exited with status 137" in out, out
    # the bag reads back
    info = bag_info(tmp_path / "bags" / "walk")
    assert info.truncated == (victim == "recorder"), (victim, info.format())
    assert info.topics["/lgrhp/terrain"].count == 1 and info.topics["/lgrhp/robot_state"].count > 0
    # every other node exited cleanly: status 0 as the launcher saw it (or, the launcher killed,
    # on its parent's death signal), and no crash in its log
    launcher_log = out
    for node in NODES:
        if node == victim:
            continue
        assert not crash_lines(logs / f"{node}.log"), (node, crash_lines(logs / f"{node}.log"))
        if victim != "launcher":
            statuses = {m.group(1): int(m.group(2)) for m in STOPPED.finditer(launcher_log)}
            assert statuses.get(node) == 0, (node, statuses, launcher_log[-3000:])
    if victim != "recorder":
        assert (tmp_path / "bags" / "walk" / "metadata.yaml").exists(), "the recorder did not close the bag"


def _graph_without(victim: str, tmp_path: Path, cycles: int) -> tuple[dict[str, str], str]:
    """The ./lgrhp run graph's node command lines, the victim's apart (started outside the
    launcher, so that its death does not end the run)."""
    import argparse

    from lgrhp_cli.__main__ import graph_nodes

    args = argparse.Namespace(terrain=None, family="flat", seed=0, cycles=cycles, method="lgrhp", prediction_steps=1,
                              no_sim=False, sim_mode="synchronized", push_at=None)
    nodes, _ = graph_nodes(args, "walk", tmp_path / "bags")
    nodes = {k: f"{venv_script(v.split()[0])} {v.split(' ', 1)[1]}" for k, v in nodes.items()}
    return {k: v for k, v in nodes.items() if k != victim}, nodes[victim]


@pytest.mark.parametrize("victim", ["planner", "oracle"])
def test_a_restarted_planner_or_oracle_is_picked_up_and_the_walk_resumes(victim, processes, ros_env, tmp_path, run_marker):
    """The victim is killed while the robot walks and started again in the same domain: the
    cycle in flight falls back (the controller stands, then asks for the cycle again), the new
    node answers, and the walk resumes and completes."""
    from lgrhp_core.cycle import FALLBACK
    from lgrhp_offline.analysis import cycle_reports, step_starts

    cycles = 6
    nodes, victim_cmd = _graph_without(victim, tmp_path, cycles)
    # the restart (imports, checkpoint, discovery) on 2 loaded cores can outlast the default 3
    # attempts' stands once the synchronized loop runs faster than real time: 8 attempts
    max_attempts = 8
    nodes["controller"] += f" -p max_attempts:={max_attempts}"
    env = dict(ros_env, LGRHP_TEST_MARKER=run_marker)
    launcher = processes.start("launcher", [str(REPO / "ros_ws" / "launch_graph.sh"), "--run-dir", str(tmp_path / "run"),
                                            "--domain-id", ros_env["ROS_DOMAIN_ID"], *[f"{k}={v}" for k, v in nodes.items()]],
                               env=env)
    first = processes.start(f"{victim}_1", ["bash", "-c", f"exec {victim_cmd}"], env=env)
    planner_log = (tmp_path / "run" / "logs" / "planner.log") if victim != "planner" else first.log_path
    wait_for(lambda: planner_log.exists() and "cycle 1:" in planner_log.read_text(), 240, what="two planned cycles")
    first.send_signal(signal.SIGKILL)
    first.wait(timeout=30)
    time.sleep(1.0)
    second = processes.start(f"{victim}_2", ["bash", "-c", f"exec {victim_cmd}"], env=env)
    assert launcher.wait(timeout=300) == 0, launcher.log_path.read_text()[-3000:]  # the controller ended the walk
    bag = tmp_path / "bags" / "walk"
    starts = step_starts(bag)
    executed = sorted({s.executed_cycle for s in starts if s.mode != FALLBACK and s.executed_cycle >= 0})
    assert executed == list(range(cycles)), executed  # every step walked, in order
    fallbacks = [s for s in starts if s.mode == FALLBACK]
    assert 1 <= len(fallbacks) < max_attempts, [(s.plan_cycle, s.reason) for s in fallbacks]
    reports = cycle_reports(bag)
    assert {r.cycle for r in reports} == set(range(cycles))
    Processes_stop = type(processes).stop
    assert Processes_stop(second) == 0, second.log_path.read_text()[-2000:]
