"""./lgrhp's set-up cannot race: a command that finds the environment unset while another
command's set-up holds the lock waits for it, then goes on with the environment that set-up made
instead of starting a second set-up in the same folder."""
from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from ros_helpers import REPO

VENV = Path(sys.prefix)  # the project's environment these tests run in
STAMP = ".lgrhp-setup-stamp"


@pytest.fixture
def unset_env(tmp_path):
    """An environment folder that is the project's one but without its set-up stamp, as while a
    first set-up is still running: its pieces linked to the real environment's."""
    if not (VENV / STAMP).exists():
        pytest.skip("not run from the project's environment")
    venv = tmp_path / "venv"
    venv.mkdir()
    for entry in VENV.iterdir():
        if entry.name != STAMP:
            (venv / entry.name).symlink_to(entry)
    return venv


def test_a_second_command_waits_for_the_set_up_in_progress(unset_env):
    lock = open(f"{unset_env}.setup-lock", "w")
    fcntl.flock(lock, fcntl.LOCK_EX)  # the first command's set-up, in progress
    proc = subprocess.Popen([str(REPO / "lgrhp"), "--help"], env={**os.environ, "LGRHP_VENV": str(unset_env)},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(3.0)
        assert proc.poll() is None, f"it did not wait: {proc.communicate()}"
        # the first set-up ends: it writes the stamp and releases the lock
        (unset_env / STAMP).write_text((VENV / STAMP).read_text())
        fcntl.flock(lock, fcntl.LOCK_UN)
        out, err = proc.communicate(timeout=60)
    finally:
        lock.close()
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert "waiting for the set-up in progress" in err
    assert "[lgrhp setup" not in err, f"a second set-up ran: {err}"
    assert "usage" in out.lower()
