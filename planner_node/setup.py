"""colcon's entry to lgrhp_planner (an ament_python package; metadata in pyproject.toml)."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "ros_ws"))
from ament_python_setup import setup_package  # noqa: E402

setup_package("lgrhp_planner", share={'data': ['lgrhp_planner/data/*.json']})
