"""Running the node graph through ros_ws/launch_graph.sh, with a run's own domain id."""
from __future__ import annotations

import contextlib
import ctypes
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from lgrhp_ros.env import DomainIdLease, clean_shared_memory, ros_environment


def repo_root() -> Path:
    """The repository (``./lgrhp`` sets LGRHP_ROOT; an editable install finds it from this file)."""
    return Path(os.environ.get("LGRHP_ROOT", Path(__file__).resolve().parents[2]))


def ros_arg_list(params: dict[str, object]) -> list[str]:
    """``["--ros-args", "-p", "k:=v", ...]`` for a node's argv."""
    args = ["--ros-args"] if params else []
    for k, v in params.items():
        args += ["-p", f"{k}:={v}"]
    return args


def ros_args(params: dict[str, object]) -> str:
    """``--ros-args -p k:=v ...`` quoted for a node command line run by a shell."""
    return " ".join(shlex.quote(a) for a in ros_arg_list(params))


@dataclass
class GraphRun:
    returncode: int
    run_dir: Path
    domain_id: int


def launch(nodes: dict[str, str], run_dir: Path, duration_s: float | None = None,
           on_poll: Callable[[], None] | None = None, lease: DomainIdLease | None = None) -> GraphRun:
    """Run the launcher in the foreground with ``nodes`` ({name: command line}); ``on_poll()`` is
    called every 0.2 s while it runs (e.g. to show the nodes' progress). ``lease``: the run's
    domain id, held by the caller (default: a free one, leased for the run)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    with contextlib.nullcontext(lease) if lease is not None else DomainIdLease() as lease:
        cmd = [str(repo_root() / "ros_ws" / "launch_graph.sh"), "--run-dir", str(run_dir),
               "--domain-id", str(lease.domain_id)]
        if duration_s is not None:
            cmd += ["--duration", str(duration_s)]
        cmd += [f"{name}={line}" for name, line in nodes.items()]
        env = ros_environment(lease.domain_id, run_dir / "logs")
        proc = subprocess.Popen(cmd, env=env, preexec_fn=sigterm_when_the_parent_dies)
        # a SIGTERM of this process (`timeout`, `kill`, a script's job control) stops the graph
        # as Ctrl-C does, instead of ending this process and leaving the launcher running
        in_main_thread = threading.current_thread() is threading.main_thread()  # where handlers can be set
        previous = signal.signal(signal.SIGTERM, _raise_terminated) if in_main_thread else None
        try:
            try:
                while on_poll is not None and proc.poll() is None:
                    on_poll()
                    time.sleep(0.2)
                code = proc.wait()
                if on_poll is not None:
                    on_poll()
            except (KeyboardInterrupt, Terminated) as exc:
                # Ctrl-C in a terminal reaches the launcher too; a signal sent to this process
                # alone does not: pass it on (a second SIGINT or SIGTERM is harmless there), and
                # let the launcher stop its nodes
                with contextlib.suppress(ProcessLookupError):
                    proc.send_signal(signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT)
                code = _wait_uninterrupted(proc)
        finally:
            if in_main_thread:
                signal.signal(signal.SIGTERM, previous)
        clean_shared_memory()  # the stopped nodes' Fast DDS segments
        return GraphRun(code, run_dir, lease.domain_id)


class Terminated(Exception):
    """SIGTERM reached the process that runs the launcher."""


def _raise_terminated(signum, frame) -> None:
    raise Terminated()


def _wait_uninterrupted(proc: subprocess.Popen) -> int:
    """The launcher's exit status, waiting through further Ctrl-C / SIGTERM while it stops."""
    while True:
        try:
            return proc.wait()
        except (KeyboardInterrupt, Terminated):
            continue


def sigterm_when_the_parent_dies() -> None:
    """The kernel sends the calling process SIGTERM when its parent dies, however (PR_SET_PDEATHSIG;
    even by SIGKILL): run in the launcher's process before it starts (a Popen ``preexec_fn``), and by
    each node at start-up, so no graph outlives whoever started it."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM), 0, 0, 0)  # 1: PR_SET_PDEATHSIG


def new_run_name() -> str:
    return time.strftime("run_%Y%m%d_%H%M%S", time.gmtime())
