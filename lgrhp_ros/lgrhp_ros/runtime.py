"""Running an rclpy node as a process: the one ``main`` every node shares.

Every node's console script calls :func:`run_node` with its node class, so all of them accept the
usual ``--ros-args -p name:=value`` arguments, spin the same way and stop the same way (SIGINT,
SIGTERM, or the node raising SystemExit with its exit status). Node defaults come from the
``nodes`` section of the project configuration (:func:`declare_parameters`), not from the code.
"""
from __future__ import annotations

import faulthandler
import gc
import os
import re
import signal
import sys
import time
from pathlib import Path
from typing import Callable

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException

from lgrhp_core.config import ConfigError, load_config

#: the recorder node's name: nodes that must not start before it listens look for it
RECORDER_NODE = "recorder"
#: the terrain node's name: it listens to the step starts for the end of an episode, so it is not
#: the planner the controller waits for
TERRAIN_NODE = "terrain"
#: the scene node's name: it draws what the graph publishes and is waited for by no one
SCENE_NODE = "scene"
#: the line every node writes to its log on the way out, and the pattern that reads it back
#: (name, CPU time [s], wall time [s] or "nan"; ``lgrhp_offline.analysis.node_cpu_times``)
CPU_LINE = "[{name}] CPU time {cpu_s:.2f} s in {wall_s:.2f} s wall"
CPU_LINE_PATTERN = re.compile(r"\[([\w-]+)\] CPU time ([0-9.]+) s in ([0-9.]+|nan) s wall")
#: subscribers that are not the node a publisher waits for
OBSERVER_NODES = frozenset({RECORDER_NODE, TERRAIN_NODE, SCENE_NODE})


#: the name rmw gives a subscription whose node its participant has not identified yet: the
#: endpoint is discovered before the graph message naming its node (seen in CI: such a
#: subscription of an observer node looked like a planner to the controller)
UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"


def subscriber_names(node, topic: str) -> set[str]:
    """Names of the nodes subscribed to ``topic``, as ``node``'s DDS participant has discovered
    them (discovery is per pair of processes and can lag seconds behind a node's start). A
    subscription whose node is not named yet is left out: it is not known whose it is."""
    return {info.node_name for info in node.get_subscriptions_info_by_topic(topic)} - {UNKNOWN_NODE_NAME}


def node_defaults(node_name: str) -> dict:
    """The default parameters of ``node_name`` from the configuration's ``nodes`` section."""
    return dict(load_config().get("nodes", {}).get(node_name, {}))


def declare_parameters(node, node_name: str | None = None, extra: dict | None = None) -> dict:
    """Declare every parameter the configuration lists for this node (defaults from
    ``nodes.<name>``, plus ``extra`` {name: default} taken from other sections), and return
    {name: value} as overridden by ``--ros-args -p``. All are read-only: a node reads its
    parameters once, at start-up, so a change at run time would do nothing (refused, saying so).
    The graph's nodes spin on the lean executor, without parameter services: ``ros2 param``
    does not reach them, ``--ros-args -p`` sets them."""
    name = node_name or node.get_name()
    defaults = {**node_defaults(name), **(extra or {})}
    descriptor = ParameterDescriptor(read_only=True, description=f"read at start-up; default: lgrhp.yaml nodes.{name}")
    return {key: node.declare_parameter(key, value, descriptor).value for key, value in defaults.items()}


def die_with_the_launcher() -> None:
    """Started by ros_ws/launch_graph.sh (``LGRHP_LAUNCHER_PID``): ask the kernel for SIGTERM when
    the launcher dies (PR_SET_PDEATHSIG), and stop at once if it is already gone, so that no node
    outlives its supervisor, however that ends."""
    from lgrhp_ros.launch import sigterm_when_the_parent_dies

    launcher = os.environ.get("LGRHP_LAUNCHER_PID")
    if not launcher or not sys.platform.startswith("linux"):
        return
    sigterm_when_the_parent_dies()
    if os.getppid() != int(launcher):
        os.kill(os.getpid(), signal.SIGTERM)


def use_realtime_priority(priority: int) -> str:
    """Run the calling thread (and the threads it starts from now on) under SCHED_FIFO at
    ``priority`` (1-99; 0: leave the scheduling as it is), as ros2_control runs its control
    loop. A 500 Hz node at normal priority waits for a core whenever the other nodes keep both
    busy: in the graph the controller's tick took 0.61-0.89 ms of wall time of which only
    0.48-0.69 ms on a core. Without the privilege (root, CAP_SYS_NICE or an ``rtprio`` limit in
    /etc/security/limits.conf) the thread keeps normal scheduling. Returns what it did, for the
    node's log."""
    if priority <= 0:
        return "normal scheduling"
    if not hasattr(os, "sched_setscheduler"):
        return "normal scheduling (no SCHED_FIFO on this platform)"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))
    except (PermissionError, OSError) as exc:
        return f"normal scheduling (SCHED_FIFO {priority} not permitted: {exc.strerror or exc})"
    return f"SCHED_FIFO priority {priority}"


#: the longest a node's wait blocks before it looks at the context again [s]
SHUTDOWN_POLL_S = 0.25


def spin_until_shutdown(node) -> None:
    """rclpy.spin, but each wait ends after :data:`SHUTDOWN_POLL_S`: rclpy's signal handler wakes
    the executor before it shuts the context down, so an executor that looks at the context
    between the two and then waits without a timeout sleeps forever (a terrain node outlived
    its killed launcher in CI that way: no message comes to wake it)."""
    executor = rclpy.get_global_executor()  # as rclpy.spin: it lives as long as the process
    executor.add_node(node)
    try:
        while executor.context.ok():
            executor.spin_once(timeout_sec=SHUTDOWN_POLL_S)
    finally:
        executor.remove_node(node)


def _start_profile():
    """A running cProfile.Profile when ``LGRHP_PROFILE_DIR`` asks for one, else None."""
    if not os.environ.get("LGRHP_PROFILE_DIR"):
        return None
    import cProfile

    profile = cProfile.Profile()
    profile.enable()
    return profile


def _write_profile(profile, node) -> None:
    if profile is None:
        return
    from pathlib import Path

    profile.disable()
    out = Path(os.environ["LGRHP_PROFILE_DIR"])
    out.mkdir(parents=True, exist_ok=True)
    name = node.get_name() if node is not None else Path(sys.argv[0]).name
    profile.dump_stats(str(out / f"{name}.pstats"))
    print(f"[{name}] profile: {out / (name + '.pstats')}", file=sys.stderr, flush=True)


def process_age_s() -> float:
    """Wall time since this process started (Linux: its start time in /proc/self/stat, so the
    imports before :func:`run_node` count, as they do in its CPU time); NaN where unknown."""
    try:
        fields = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
        started_s = int(fields[19]) / os.sysconf("SC_CLK_TCK")  # field 22: start time after boot, clock ticks
        return time.clock_gettime(time.CLOCK_BOOTTIME) - started_s
    except (OSError, ValueError, IndexError, AttributeError):
        return float("nan")


def run_node(make_node: Callable[[], object], args: list[str] | None = None, lean: bool = False,
             batch_period_s: float = 0.0) -> int:
    """Create the node with ``make_node()`` (its class) after rclpy.init, spin it, and return an
    exit code.

    How it spins: ``lean`` with :class:`lgrhp_ros.executor.LeanExecutor` (the 500 Hz nodes;
    ``batch_period_s`` > 0: waking at most once per that period, for nodes that only listen);
    a node with a ``step()`` method (the planner, whose cycles spin the node themselves) is
    spun once per 50 ms (with its own ``spin_once(timeout_s)`` if it has one) and stepped after
    it until ``step()`` returns False; otherwise rclpy's single-threaded executor.

    The node may define ``close()``: it is called once on the way out (after SIGINT or
    SIGTERM too), before the context shuts down, e.g. to finalise a file.

    With ``LGRHP_PROFILE_DIR`` set, the spin runs under cProfile and the profile is written to
    ``<dir>/<node name>.pstats`` on the way out (read it with ``python -m pstats``): how a node's
    time splits in the running graph, middleware included.
    """
    faulthandler.enable()  # a crash in a binding prints the Python stack into the node's log
    rclpy.init(args=sys.argv if args is None else args)
    die_with_the_launcher()  # after init: rclpy's SIGTERM handler stops the node cleanly
    node = None
    code = 0
    signalled = False  # stopped by SIGINT / SIGTERM (rclpy's handler shuts the context down)
    profile = _start_profile()
    try:
        try:
            node = make_node()
        except ConfigError as exc:  # refused at start-up: say which value, no traceback
            print(f"[{getattr(make_node, '__name__', 'node')}] configuration error: {exc}", file=sys.stderr, flush=True)
            raise SystemExit(2) from None
        if lean:
            from lgrhp_ros.executor import LeanExecutor

            LeanExecutor(node, batch_period_s).spin()
        elif hasattr(node, "step"):
            spin_once = getattr(node, "spin_once", None) or (lambda timeout_s: rclpy.spin_once(node, timeout_sec=timeout_s))
            while rclpy.ok():
                spin_once(0.05)
                if not node.step():
                    break
        else:
            spin_until_shutdown(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        signalled = True
    except SystemExit as exc:
        code = int(exc.code or 0)
    except Exception:  # noqa: BLE001 - re-raised unless the node was being stopped
        # a SIGINT / SIGTERM shuts the context down while the node works (a planner mid-solve):
        # its next publish fails, which is the stop, not a crash
        if rclpy.ok():
            raise
        signalled = True
        print(f"[{getattr(node, 'get_name', lambda: 'node')()}] stopped while working", file=sys.stderr, flush=True)
    finally:
        # cyclic garbage holding rcl objects dies now, while the node and the context it needs
        # are still alive, not in the middle of close() (the recorder's exit segfault)
        gc.collect()
        _write_profile(profile, node)
        # the process's CPU time, all its threads (the middleware's too): where a graph's cores went
        name = node.get_name() if node is not None else "node"
        print(CPU_LINE.format(name=name, cpu_s=time.process_time(), wall_s=process_age_s()), file=sys.stderr, flush=True)
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
        if signalled or not rclpy.ok():
            # stopped by a signal, whose handler shuts the context down on rclpy's own thread:
            # destroying the node meanwhile or after that can crash in the middleware (a segfault
            # in destroy_node, seen in the recorder when rclpy.ok() was still true at this check).
            # What had to be written is written (close()); the kernel releases the rest.
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
        if node is not None:
            node.destroy_node()
        # a signal that came after the check above has shut the context down meanwhile (rclpy's
        # handler does it on its own thread): shutting down twice raised and made the exit 1
        rclpy.try_shutdown()
    return code
