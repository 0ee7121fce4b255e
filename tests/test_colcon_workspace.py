"""The node packages in a ROS 2 user's workspace: colcon (colcon-core, colcon-ros) builds them as
ament_python packages into a scratch workspace; a node starts from the install space with
--ros-args and reads its data from share/<package>/ through the ament index."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from ros_helpers import REPO, spin_until

#: the repository's ament_python packages: {folder: ROS package}
PACKAGES = {"lgrhp_core": "lgrhp_core", "lgrhp_ros": "lgrhp_ros", "bags": "lgrhp_bags", "planner_node": "lgrhp_planner",
            "oracle_node": "lgrhp_oracle", "controller_node": "lgrhp_controller", "sim_node": "lgrhp_sim"}


def install_environment(install: Path, base: dict) -> dict:
    """What ``source install/setup.sh`` sets, for a workspace of plain Python packages."""
    prefixes = [str(install / pkg) for pkg in PACKAGES.values()]
    site = [str(install / pkg / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages")
            for pkg in PACKAGES.values()]
    return dict(base, AMENT_PREFIX_PATH=os.pathsep.join([*prefixes, base.get("AMENT_PREFIX_PATH", sys.prefix)]),
                PYTHONPATH=os.pathsep.join(site))


def test_colcon_builds_the_packages_and_a_node_runs_from_the_install_space(processes, rcl_node, ros_env, tmp_path):
    import xml.etree.ElementTree as ET

    from lgrhp_msgs.msg import Terrain
    from lgrhp_ros import topics

    src = tmp_path / "src"
    src.mkdir()
    for folder, package in PACKAGES.items():
        manifest = ET.parse(REPO / folder / "package.xml").getroot()
        assert manifest.get("format") == "3" and manifest.findtext("name") == package
        assert manifest.find("export/build_type").text == "ament_python"
        (src / folder).symlink_to(REPO / folder)
    env = dict(ros_env, PATH=f"{Path(sys.prefix) / 'bin'}{os.pathsep}{os.environ['PATH']}",
               AMENT_PREFIX_PATH=sys.prefix)
    build = subprocess.run([str(Path(sys.prefix) / "bin" / "colcon"), "--log-base", str(tmp_path / "log"), "build",
                            "--base-paths", str(src), "--build-base", str(tmp_path / "build"),
                            "--install-base", str(tmp_path / "install")],
                           cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    finished = {line.split()[2] for line in build.stdout.splitlines() if line.startswith("Finished <<< ")}
    assert finished == set(PACKAGES.values()), build.stdout[-2000:]
    install = tmp_path / "install"
    for package in PACKAGES.values():
        assert (install / package / "share" / package / "package.xml").exists()
        assert (install / package / "share" / "ament_index" / "resource_index" / "packages" / package).exists()
    # executables where ros2 run looks; data under share/
    assert (install / "lgrhp_planner" / "lib" / "lgrhp_planner" / "lgrhp-planner").exists()
    assert (install / "lgrhp_oracle" / "share" / "lgrhp_oracle" / "checkpoints" / "oracle_CS1.pt").exists()
    run_env = install_environment(install, ros_env)
    where = subprocess.run([sys.executable, "-P", "-c",
                            "import lgrhp_oracle.model as m, lgrhp_core.config as c, lgrhp_planner.kinematics as k; "
                            "print(m.__file__); print(m.CHECKPOINT_DIR); print(c.config_file()); print(k.DATA_FILE)"],
                           env=run_env, capture_output=True, text=True, timeout=120)
    assert where.returncode == 0, where.stderr
    module, checkpoints, config, polytope = where.stdout.split()
    assert module.startswith(str(install / "lgrhp_oracle" / "lib"))  # not the source tree
    assert checkpoints == str(install / "lgrhp_oracle" / "share" / "lgrhp_oracle" / "checkpoints")
    assert config == str(install / "lgrhp_core" / "share" / "lgrhp_core" / "config" / "lgrhp.yaml")
    assert polytope == str(install / "lgrhp_planner" / "share" / "lgrhp_planner" / "data" / "com_polytopes.json")
    # a node from the install space, with --ros-args, publishes on the graph
    got = []
    rcl_node.create_subscription(Terrain, topics.TERRAIN, got.append, topics.latched_qos())
    node = processes.start("terrain", [str(install / "lgrhp_sim" / "lib" / "lgrhp_sim" / "lgrhp-terrain"),
                                       "--ros-args", "-p", "family:=CS2", "-p", "seed:=3"], env=run_env)
    assert spin_until(rcl_node, lambda: bool(got), 60.0), node.log_path.read_text()
    assert got[0].name == "CS2_00003"
    processes.stop(node)
