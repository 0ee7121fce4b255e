"""Node parameters: declared from the configuration, set at start-up with --ros-args, and
read-only afterwards (a node reads them once, so a change at run time is refused)."""
from __future__ import annotations

from ros_helpers import venv_script


def test_a_started_node_refuses_to_change_a_parameter(processes, rcl_node):
    import rclpy
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    # the planner keeps rclpy's parameter services (the 500 Hz nodes, the oracle and the terrain
    # node spin on the lean executor, without them)
    processes.start("planner", [venv_script("lgrhp-planner"), "--ros-args", "-p", "prediction_steps:=3"])
    get = rcl_node.create_client(GetParameters, "/planner/get_parameters")
    put = rcl_node.create_client(SetParameters, "/planner/set_parameters")
    assert get.wait_for_service(timeout_sec=60) and put.wait_for_service(timeout_sec=10)

    def call(client, request):
        future = client.call_async(request)
        rclpy.spin_until_future_complete(rcl_node, future, timeout_sec=20)
        return future.result()

    values = call(get, GetParameters.Request(names=["prediction_steps", "method"])).values
    assert [values[0].integer_value, values[1].string_value] == [3, "lgrhp"]  # override, config
    new = Parameter(name="prediction_steps", value=ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=5))
    result = call(put, SetParameters.Request(parameters=[new])).results[0]
    assert not result.successful and "read-only" in result.reason, result
    assert call(get, GetParameters.Request(names=["prediction_steps"])).values[0].integer_value == 3


def test_a_node_writes_its_profile_when_asked(processes, ros_env, tmp_path):
    """LGRHP_PROFILE_DIR: the node's spin runs under cProfile, written on the way out (SIGINT)."""
    import pstats

    from ros_helpers import wait_for

    profiles = tmp_path / "profiles"
    proc = processes.start("profiled", [venv_script("lgrhp-terrain")], env={**ros_env, "LGRHP_PROFILE_DIR": str(profiles)})
    wait_for(lambda: "published terrain" in proc.log_path.read_text(), 60, what="the terrain node's start")
    assert processes.stop(proc) == 0, proc.log_path.read_text()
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
