"""The ROS 2 environment of a run: loopback-only discovery, a domain id of the run's own.

Nothing here imports ROS: it prepares environments for processes that do.
"""
from __future__ import annotations

import fcntl
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

# Fast DDS supports domain ids up to 232, but above 101 a domain's ports reach into Linux's
# ephemeral port range (ROS 2's advice: 0-101); we lease ids from 1-101 so that concurrent runs
# and tests on one machine never share a domain (0, the default, is left to other ROS software).
DOMAIN_ID_RANGE = range(1, 102)


class DomainIdInUse(RuntimeError):
    """The domain id asked for is leased by another run (a running graph or test)."""


class DomainIdLease:
    """Holds an exclusive, machine-wide lease on a ROS domain id (an flock'ed file) until
    released or the process exits. Use as a context manager or call ``release()``.
    ``preferred``: that id or :class:`DomainIdInUse`; default: a free one of ``DOMAIN_ID_RANGE``."""

    def __init__(self, preferred: int | None = None) -> None:
        self._fd: int | None = None
        lock_dir = Path(tempfile.gettempdir()) / "lgrhp-domain-ids"
        lock_dir.mkdir(exist_ok=True)
        candidates = list(DOMAIN_ID_RANGE)
        start = (os.getpid() * 7919) % len(candidates)
        candidates = candidates[start:] + candidates[:start]
        if preferred is not None:
            candidates = [preferred]
        for domain_id in candidates:
            fd = os.open(lock_dir / f"{domain_id}.lock", os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                continue
            self.domain_id, self._fd = domain_id, fd
            return
        if preferred is not None:
            raise DomainIdInUse(f"ROS domain id {preferred} is in use by another run on this machine (its lease "
                                f"{lock_dir / f'{preferred}.lock'} is held): choose another, or leave it to the launcher")
        raise RuntimeError(f"no free ROS domain id among {candidates[0]}..{candidates[-1]}")

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> "DomainIdLease":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def ros_environment(domain_id: int, log_dir: str | Path, base: dict[str, str] | None = None) -> dict[str, str]:
    """An environment for ROS processes of one run: loopback-only DDS, its own domain id and
    log folder, the project's environment prefix on the ament index."""
    env = dict(os.environ if base is None else base)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_LOG_DIR"] = str(log_dir)
    env["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
    env.pop("ROS_STATIC_PEERS", None)
    prefix = sys.prefix
    paths = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if prefix not in paths:
        env["AMENT_PREFIX_PATH"] = os.pathsep.join([prefix, *paths])
    bin_dir = os.path.join(prefix, "bin")
    if env.get("PATH", "").split(os.pathsep)[0] != bin_dir:
        env["PATH"] = os.pathsep.join([bin_dir, env.get("PATH", "")])
    env["PYTHONUNBUFFERED"] = "1"
    return env


def clean_shared_memory(timeout_s: float = 30.0) -> int:
    """Remove Fast DDS's shared-memory segments and ports that no live process holds (``fastdds
    shm clean``); returns how many segments it removed (-1: the tool is not installed).

    A node stopped by a signal exits without destroying its participant
    (:func:`lgrhp_ros.runtime.run_node`), and a killed one cannot, so every graph run would leave
    its nodes' segments in /dev/shm, which is memory, until the machine restarts. Segments of
    running processes are locked by them and stay.
    """
    tool = os.path.join(sys.prefix, "bin", "fastdds")
    if not os.path.exists(tool):
        return -1
    try:
        out = subprocess.run([tool, "shm", "clean"], capture_output=True, text=True, timeout=timeout_s).stdout
    except (OSError, subprocess.TimeoutExpired):
        return -1
    found = re.search(r"(\d+) zombie segments cleaned", out)
    return int(found.group(1)) if found else 0
