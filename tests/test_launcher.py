"""ros_ws/launch_graph.sh: loopback graph runs that leave no process behind, however they end."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from ros_helpers import REPO, venv_script, wait_for

LAUNCHER = str(REPO / "ros_ws" / "launch_graph.sh")


def _pids_with_marker(marker: str) -> list[int]:
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            env = (entry / "environ").read_bytes()
        except OSError:
            continue
        if marker.encode() in env and int(entry.name) != os.getpid():
            pids.append(int(entry.name))
    return pids


def _launch(processes, ros_env, tmp_path, nodes: dict[str, str], *extra: str) -> tuple[subprocess.Popen, str]:
    marker = f"LGRHP_TEST_MARKER_{os.getpid()}_{time.monotonic_ns()}"
    env = dict(ros_env, LGRHP_TEST_MARKER=marker)
    args = [LAUNCHER, "--run-dir", str(tmp_path / "run"), "--domain-id", ros_env["ROS_DOMAIN_ID"], *extra]
    args += [f"{k}={v}" for k, v in nodes.items()]
    return processes.start("launcher", args, env=env), marker


def _graph(tmp_path) -> dict[str, str]:
    return {
        "recorder": f"{venv_script('lgrhp-recorder')} --ros-args -p output_dir:={tmp_path / 'bags'} -p bag_name:=run",
        "terrain": f"{venv_script('lgrhp-terrain')} --ros-args -p family:=CS1 -p seed:=3",
    }


def _assert_no_process_left(marker: str) -> None:
    wait_for(lambda: not _pids_with_marker(marker), 10, what="every graph process to exit")


def test_normal_end_after_duration(processes, ros_env, tmp_path):
    from lgrhp_bags.reader import bag_info

    proc, marker = _launch(processes, ros_env, tmp_path, _graph(tmp_path), "--duration", "4")
    assert proc.wait(timeout=60) == 0, proc.log_path.read_text()
    _assert_no_process_left(marker)
    info = bag_info(tmp_path / "bags" / "run")
    assert not info.truncated and info.topics["/lgrhp/terrain"].count == 1
    assert info.topics["/lgrhp/terrain"].type_name == "lgrhp_msgs/msg/Terrain"
    # the recorded QoS is the publisher's own (reliable, transient local) as DDS discovery reports
    # it (history and depth unknown to a remote subscriber: 3, 0), one entry per publisher, as
    # rosbag2 stores it
    from lgrhp_bags.reader import BagReader

    qos = next(BagReader(tmp_path / "bags" / "run").messages(topics=["/lgrhp/terrain"])).qos_yaml
    assert qos.count("- history:") == 1 and "reliability: 1\n" in qos and "durability: 1\n" in qos, qos


def test_sigterm_stops_everything(processes, ros_env, tmp_path):
    proc, marker = _launch(processes, ros_env, tmp_path, _graph(tmp_path))
    wait_for(lambda: (tmp_path / "bags" / "run").exists(), 30, what="the recorder to start")
    wait_for(lambda: len(_pids_with_marker(marker)) >= 3, 30, what="the nodes to start")
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 143
    _assert_no_process_left(marker)
    # the recorder was stopped gracefully: the bag is complete
    assert (tmp_path / "bags" / "run" / "metadata.yaml").exists()


def test_crashing_node_is_named_and_stops_the_rest(processes, ros_env, tmp_path):
    nodes = _graph(tmp_path)
    nodes["crasher"] = f"{sys.executable} -c 'import time, sys; time.sleep(3); sys.exit(3)'"
    proc, marker = _launch(processes, ros_env, tmp_path, nodes)
    assert proc.wait(timeout=60) == 1
    out = proc.log_path.read_text()
    assert "node 'crasher' exited with status 3" in out
    _assert_no_process_left(marker)
    assert (tmp_path / "bags" / "run" / "metadata.yaml").exists()


def test_node_that_ignores_sigint_is_still_stopped(processes, ros_env, tmp_path):
    nodes = {"stubborn": f"{sys.executable} -c 'import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); "
                         f"signal.signal(signal.SIGTERM, signal.SIG_IGN); time.sleep(600)'"}
    ros_env = dict(ros_env, LGRHP_STOP_GRACE_S="2")  # SIGINT, 2 s, SIGTERM, 2 s, SIGKILL
    t0 = time.monotonic()
    proc, marker = _launch(processes, ros_env, tmp_path, nodes, "--duration", "1")
    assert proc.wait(timeout=60) == 0
    _assert_no_process_left(marker)
    assert time.monotonic() - t0 < 20  # the grace periods asked for, not the default 10 s each
    assert "nodes still running after SIGTERM, escalating" in proc.log_path.read_text()


def test_bad_terrain_file_fails_with_named_node(processes, ros_env, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "lgrhp-terrain", "format_version": 1, "surfaces": []}')
    nodes = {"terrain": f"{venv_script('lgrhp-terrain')} --ros-args -p terrain_file:={bad}"}
    proc, marker = _launch(processes, ros_env, tmp_path, nodes)
    assert proc.wait(timeout=60) == 1
    out = proc.log_path.read_text()
    assert "node 'terrain' exited" in out and "missing key 'sequence'" in out
    _assert_no_process_left(marker)


def test_run_refuses_to_overwrite_an_existing_bag(tmp_path):
    """./lgrhp run with the name of a recorded bag stops before starting anything (else the
    recorder would refuse and the summary would be the old bag's)."""
    (tmp_path / "bags" / "walk").mkdir(parents=True)
    (tmp_path / "bags" / "walk" / "walk_0.mcap").write_bytes(b"old")
    out = subprocess.run([str(REPO / "lgrhp"), "run", "--name", "walk", "--output-dir", str(tmp_path / "bags"),
                          "--run-dir", str(tmp_path / "run")], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "exists already" in out.stderr, out.stderr
    assert not (tmp_path / "run").exists()


def test_run_refuses_a_domain_id_out_of_range_or_in_use(tmp_path):
    """--domain-id outside 0-101, or one another run holds, stops ./lgrhp run before anything starts."""
    from lgrhp_ros.env import DomainIdLease

    def run(domain_id: int):
        return subprocess.run([str(REPO / "lgrhp"), "run", "--family", "flat", "--method", "baseline", "--domain-id",
                               str(domain_id), "--output-dir", str(tmp_path / "bags"), "--run-dir", str(tmp_path / "run")],
                              capture_output=True, text=True, timeout=120)

    out = run(150)
    assert out.returncode == 2 and "--domain-id 150 is outside 0-101" in out.stderr, out.stderr
    with DomainIdLease() as held:  # a running graph's lease
        out = run(held.domain_id)
    assert out.returncode == 2 and f"ROS domain id {held.domain_id} is in use" in out.stderr, out.stderr
    assert not (tmp_path / "run").exists()


def _fastdds_segments_of(pid: int) -> set[str]:
    """The Fast DDS segments in /dev/shm a process has mapped: its own, not the port files that
    every participant of a domain shares (another graph's may hold those)."""
    paths = {line.split()[-1] for line in Path(f"/proc/{pid}/maps").read_text().splitlines() if "/dev/shm/" in line}
    return {path for path in paths if path.startswith("/dev/shm/fastrtps_") and not path.startswith("/dev/shm/fastrtps_port")}


def test_the_shared_memory_of_a_killed_node_is_removed(processes, ros_env):
    """A node killed with SIGKILL cannot remove its Fast DDS segment from /dev/shm;
    clean_shared_memory (run after every graph run and test session) does.

    Only this node's own files are checked: another graph may run beside this test (the suite's
    parallel workers), and its segments come and go on their own."""
    from lgrhp_ros.env import clean_shared_memory

    proc = processes.start("terrain", [venv_script("lgrhp-terrain")], env=ros_env)
    wait_for(lambda: "published terrain" in proc.log_path.read_text(), 60, what="the terrain node's start")
    segments = _fastdds_segments_of(proc.pid)
    assert segments, "the terrain node maps no Fast DDS segment in /dev/shm"
    processes.stop(proc, signal.SIGKILL)
    assert all(os.path.exists(f) for f in segments), "a killed node removed its own segments"
    clean_shared_memory()  # (another graph's clean, beside this test, may remove them first)
    survivors = sorted(f for f in segments if os.path.exists(f))
    assert not survivors, f"segments of the killed node survived the clean: {survivors}"


def _launch_from_python(processes, ros_env, tmp_path) -> tuple[subprocess.Popen, str]:
    """``lgrhp_ros.launch.launch`` (what ./lgrhp run and the benchmarks call) in a process of its own,
    with one node that sleeps (as a background job of the launcher's shell it ignores SIGINT: the
    1 s grace period gets to SIGTERM quickly)."""
    marker = f"LGRHP_TEST_MARKER_{os.getpid()}_{time.monotonic_ns()}"
    ros_env = dict(ros_env, LGRHP_STOP_GRACE_S="1")
    code = ("from pathlib import Path; from lgrhp_ros.launch import launch; "
            f"print('exit', launch({{'sleeper': 'sleep 600'}}, Path({str(tmp_path / 'run')!r})).returncode, flush=True)")
    proc = processes.start("launch", [sys.executable, "-P", "-c", code], env=dict(ros_env, LGRHP_TEST_MARKER=marker))
    wait_for(lambda: "started sleeper" in proc.log_path.read_text(), 30, what="the launcher to start its node")
    return proc, marker


def test_a_sigterm_of_the_process_that_launched_the_graph_stops_the_graph(processes, ros_env, tmp_path):
    """`timeout 60 ./lgrhp run`: the signal reaches ./lgrhp alone, which passes it on."""
    proc, marker = _launch_from_python(processes, ros_env, tmp_path)
    proc.send_signal(signal.SIGTERM)  # this process only, not its group
    assert proc.wait(timeout=30) == 0
    assert "exit 143" in proc.log_path.read_text()  # the launcher stopped on SIGTERM
    _assert_no_process_left(marker)


def test_a_killed_process_that_launched_the_graph_leaves_no_graph_running(processes, ros_env, tmp_path):
    proc, marker = _launch_from_python(processes, ros_env, tmp_path)
    proc.send_signal(signal.SIGKILL)  # no handler runs: the kernel tells the launcher (PR_SET_PDEATHSIG)
    proc.wait(timeout=10)
    _assert_no_process_left(marker)
    assert "received SIGTERM, stopping the graph" in proc.log_path.read_text()
