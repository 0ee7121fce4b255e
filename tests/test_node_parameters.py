"""Node parameters: declared from the configuration, set at start-up with --ros-args, and
read-only afterwards (a node reads them once, so a change at run time is refused)."""
from __future__ import annotations

from ros_helpers import venv_script


def test_a_node_refuses_to_change_a_parameter(rcl_node):
    """The parameters come from the config (nodes.<name>) and are read-only once declared."""
    from rclpy.parameter import Parameter

    from lgrhp_ros.runtime import declare_parameters

    values = declare_parameters(rcl_node, node_name="terrain")
    assert (values["family"], values["episodes"]) == ("CS1", 1)  # the config's defaults
    result = rcl_node.set_parameters([Parameter("seed", value=values["seed"] + 2)])[0]
    assert not result.successful and "read-only" in result.reason, result
    assert rcl_node.get_parameter("seed").value == values["seed"]


def test_a_node_takes_its_parameters_at_start_up(processes):
    """--ros-args -p sets a node's parameter (the graph's nodes have no parameter services: the
    lean executor serves none, so this is the way to set them)."""
    from ros_helpers import wait_for

    proc = processes.start("terrain", [venv_script("lgrhp-terrain"), "--ros-args", "-p", "seed:=3"])
    wait_for(lambda: "published terrain" in proc.log_path.read_text(), 60, what="the terrain node's start")
    assert "published terrain CS1_00003 " in proc.log_path.read_text(), proc.log_path.read_text()


def test_a_node_writes_its_profile_when_asked(processes, ros_env, tmp_path):
    """LGRHP_PROFILE_DIR: the node's spin runs under cProfile, written on the way out (SIGINT)."""
    import pstats

    from ros_helpers import wait_for

    profiles = tmp_path / "profiles"
    proc = processes.start("profiled", [venv_script("lgrhp-terrain")], env={**ros_env, "LGRHP_PROFILE_DIR": str(profiles)})
    wait_for(lambda: "published terrain" in proc.log_path.read_text(), 60, what="the terrain node's start")
    assert processes.stop(proc) == 0, proc.log_path.read_text()
    written = sorted(profiles.glob("*"))
    assert (profiles / "terrain.pstats").exists(), f"no profile in {written}; log:\n{proc.log_path.read_text()}"
    stats = pstats.Stats(str(profiles / "terrain.pstats"))
    # the node's own work is in it (the SIGINT may come before the spin's first wait)
    assert any(name == "_publish_next" and file.endswith("terrain_node.py") for file, _, name in stats.stats), \
        "the node's work is not in the profile"


def test_a_node_logs_its_cpu_time_on_the_way_out(processes, ros_env):
    """Every node writes its process's CPU time to its log when it stops (SIGINT), and
    lgrhp_offline.analysis reads it back: what ./lgrhp run and the closed-loop benchmark report."""
    from ros_helpers import wait_for

    from lgrhp_offline.analysis import format_node_cpu, node_cpu_times

    proc = processes.start("terrain", [venv_script("lgrhp-terrain")], env=ros_env)
    wait_for(lambda: "published terrain" in proc.log_path.read_text(), 60, what="the terrain node's start")
    assert processes.stop(proc) == 0, proc.log_path.read_text()
    times = node_cpu_times(proc.log_path.parent)
    assert set(times) >= {"terrain"}, proc.log_path.read_text()
    cpu_s, wall_s = times["terrain"]
    # the node imported numpy, rclpy and the terrain generator: some CPU, less than 2 cores' worth
    assert 0.05 < cpu_s < 2 * wall_s, times
    line = format_node_cpu(times, sim_time_s=None)
    assert line.startswith("CPU time per node [s]: terrain ") and "cores busy" in line, line


def test_a_subscription_whose_node_is_not_named_yet_is_nobodys(rcl_node, monkeypatch):
    """subscriber_names: a subscription discovered before the message naming its node (rmw's
    ``_NODE_NAME_UNKNOWN_``) is left out, so the controller does not take it for a planner (in a
    CI run an observer's unnamed subscription did, and the planner missed the first step start)."""
    from rclpy.topic_endpoint_info import TopicEndpointInfo
    from std_msgs.msg import String

    from lgrhp_ros.runtime import UNKNOWN_NODE_NAME, subscriber_names

    topic = "/lgrhp_test/named_or_not"
    rcl_node.create_subscription(String, topic, lambda msg: None, 1)
    assert subscriber_names(rcl_node, topic) == {rcl_node.get_name()}
    # the discovery race, which cannot be timed from a test: one more endpoint, its node not named yet
    discovered = rcl_node.get_subscriptions_info_by_topic
    unnamed = TopicEndpointInfo(node_name=UNKNOWN_NODE_NAME, topic_type="std_msgs/msg/String")
    monkeypatch.setattr(rcl_node, "get_subscriptions_info_by_topic", lambda t: discovered(t) + [unnamed])
    assert subscriber_names(rcl_node, topic) == {rcl_node.get_name()}


def test_a_node_runs_under_sched_fifo_when_permitted(processes, ros_env, tmp_path):
    """``realtime_priority``: the recorder's (and the controller's) thread runs SCHED_FIFO at that
    priority where the machine permits it, and with normal scheduling, saying why, where not;
    0 leaves the scheduling alone."""
    import os

    from ros_helpers import wait_for

    def started(name: str, priority: int):
        proc = processes.start(name, [venv_script("lgrhp-recorder"), "--ros-args", "-p", f"output_dir:={tmp_path}",
                                      "-p", f"bag_name:={name}", "-p", f"realtime_priority:={priority}"], env=ros_env)
        wait_for(lambda: "recording into" in proc.log_path.read_text(), 60, what="the recorder's start")
        return proc, proc.log_path.read_text()

    proc, log = started("rt", 30)
    if "SCHED_FIFO priority 30" in log:
        assert os.sched_getscheduler(proc.pid) == os.SCHED_FIFO
        assert os.sched_getparam(proc.pid).sched_priority == 30
    else:
        assert "normal scheduling (SCHED_FIFO 30 not permitted" in log, log
        assert os.sched_getscheduler(proc.pid) == os.SCHED_OTHER
    assert processes.stop(proc) == 0, proc.log_path.read_text()
    proc, log = started("normal", 0)
    assert "(normal scheduling)" in log, log
    assert os.sched_getscheduler(proc.pid) == os.SCHED_OTHER
    assert processes.stop(proc) == 0, proc.log_path.read_text()


def test_nodes_refuse_contact_margins_that_cannot_be_kept(processes, ros_env):
    """A CoP margin of half the sole's width or more, or a friction share outside (0, 1], stops the
    planner and the controller at start-up (exit 2) with a message naming the key and the value."""
    import json

    for patch, words in (({"contact": {"cop_margin_m": 0.07}}, "contact.cop_margin_m = 0.07 m leaves no centre-of-pressure"),
                         ({"contact": {"friction_use_max": 1.5}}, "contact.friction_use_max = 1.5 is outside (0, 1]")):
        env = {**ros_env, "LGRHP_CONFIG_PATCH": json.dumps(patch)}
        for node in ("planner", "controller"):
            proc = processes.start(f"{node}_{next(iter(patch['contact']))}", [venv_script(f"lgrhp-{node}")], env=env)
            assert proc.wait(timeout=120) == 2, proc.log_path.read_text()
            log = proc.log_path.read_text()
            assert f"configuration error: {words}" in log and "Traceback" not in log, log
