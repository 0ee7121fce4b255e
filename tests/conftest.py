"""Fixtures for tests that start ROS processes: a leased domain id, loopback-only DDS, and
process handling that stops every process a test started, even when the test fails."""
from __future__ import annotations

import os

import pytest
from ros_helpers import Processes

from lgrhp_ros.env import DomainIdLease, clean_shared_memory, ros_environment


def pytest_sessionfinish(session, exitstatus):
    """The processes the tests stopped or killed leave Fast DDS segments in /dev/shm: remove them."""
    clean_shared_memory()


@pytest.fixture
def ros_env(tmp_path):
    """An environment dict for ROS processes, with its own domain id and log folder; also
    applied to this process (for in-process rclpy) for the test's duration."""
    with DomainIdLease() as lease:
        env = ros_environment(lease.domain_id, tmp_path / "ros_logs")
        saved = dict(os.environ)
        os.environ.update(env)
        try:
            yield env
        finally:
            os.environ.clear()
            os.environ.update(saved)


@pytest.fixture
def processes(ros_env, tmp_path):
    procs = Processes(ros_env, tmp_path)
    try:
        yield procs
    finally:
        procs.cleanup()


@pytest.fixture
def rcl_node(ros_env):
    """An in-process rclpy node on the test's own domain."""
    import rclpy

    rclpy.init()
    node = rclpy.create_node("lgrhp_test")
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown()
