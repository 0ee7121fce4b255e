"""Writes requirements.lock from the current environment: every distribution pip installed.

Run with the project's interpreter:  .venv/bin/python ros_ws/tools/freeze_lock.py
Distributions without pip's INSTALLER record are skipped: the egg-info folders that the
ROS wheels carry inside them (and lgrhp_msgs, which the set-up builds) are not packages of
a registry.
"""
import importlib.metadata as md
from pathlib import Path

HEADER = """\
# The project's pinned environment (Python 3.11): every package the set-up installs.
# Regenerate after changing dependencies:  .venv/bin/python ros_ws/tools/freeze_lock.py
# torch is written without its local version: the CPU build on disk is 2.13.0+cpu.
"""

lines = set()
for dist in md.distributions():
    if (dist.read_text("INSTALLER") or "").strip() != "pip":
        continue
    name = dist.metadata["Name"]
    if name.startswith("lgrhp"):
        continue
    version = dist.version.split("+")[0] if name == "torch" else dist.version
    lines.add(f"{name}=={version}")
out = Path(__file__).resolve().parents[2] / "requirements.lock"
out.write_text(HEADER + "\n".join(sorted(lines, key=str.lower)) + "\n")
print(f"wrote {out} ({len(lines)} packages)")
