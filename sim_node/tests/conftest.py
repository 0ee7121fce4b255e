"""Fixtures of the simulator tests: terrains, and the repository's ROS process fixtures
(``ros_env``: leased domain id and loopback-only DDS; ``processes``: processes stopped even
when a test fails; ``rcl_node``) taken from ``tests/conftest.py``, so both suites share them."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

_TESTS = Path(__file__).resolve().parents[2] / "tests"
sys.path.insert(0, str(_TESTS))  # tests/conftest.py imports its ros_helpers module
_spec = importlib.util.spec_from_file_location("lgrhp_repo_test_fixtures", _TESTS / "conftest.py")
_fixtures = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_fixtures)
ros_env, processes, rcl_node = _fixtures.ros_env, _fixtures.processes, _fixtures.rcl_node


@pytest.fixture(scope="session")
def flat_terrain():
    from lgrhp_core.terrain_gen import generate_terrain

    return generate_terrain("flat", 0)


@pytest.fixture(scope="session")
def cs2_terrain():
    from lgrhp_core.terrain_gen import generate_terrain

    return generate_terrain("CS2", 0)
