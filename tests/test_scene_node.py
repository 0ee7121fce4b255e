"""The scene node: from a terrain and the robot's state it publishes the 3D scene as markers (what
the bag keeps) and serves it live to Foxglove; a WebSocket client over loopback speaking
Foxglove's protocol (foxglove.sdk.v1) is advertised /lgrhp/scene and receives its messages."""
from __future__ import annotations

import asyncio
import json
import socket

import numpy as np
import pytest
from ros_helpers import spin_until, venv_script


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def state_messages(q: np.ndarray, names: list[str]):
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState

    base = Odometry()
    base.header.frame_id = "world"
    p, o = base.pose.pose.position, base.pose.pose.orientation
    p.x, p.y, p.z = (float(v) for v in q[:3])
    o.x, o.y, o.z, o.w = (float(v) for v in q[3:7])
    joints = JointState(name=names, position=[float(v) for v in q[7:]])
    return base, joints


async def foxglove_client(port: int, timeout_s: float = 20.0) -> tuple[dict, int]:
    """(the advertised channel of /lgrhp/scene, the bytes of the first message received on it)."""
    import websockets

    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"]) as ws:
        channel = None
        while channel is None:
            msg = json.loads(await asyncio.wait_for(ws.recv(), timeout_s))
            if msg["op"] == "advertise":
                channel = next((c for c in msg["channels"] if c["topic"] == "/lgrhp/scene"), None)
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": channel["id"]}]}))
        while True:
            data = await asyncio.wait_for(ws.recv(), timeout_s)
            # binary message data: opcode 1, subscription id (uint32 LE), timestamp (uint64), payload
            if isinstance(data, bytes) and data[0] == 1 and int.from_bytes(data[1:5], "little") == 7:
                return channel, len(data) - 13


def test_the_scene_is_published_as_markers_and_served_to_a_foxglove_client(processes, rcl_node):
    from visualization_msgs.msg import Marker, MarkerArray

    from lgrhp_core.talos import load_talos
    from lgrhp_core.terrain_gen import generate_terrain
    from lgrhp_ros import topics
    from lgrhp_ros.conversions import terrain_to_msg
    from lgrhp_sim.simulator import initial_configuration

    port = free_port()
    scene = processes.start("scene", [venv_script("lgrhp-scene"), "--ros-args", "-p", f"view_port:={port}",
                                      "-p", "rate_hz:=20.0"])
    terrain = generate_terrain("flat", 0)
    talos = load_talos()
    q = initial_configuration(terrain)
    names = list(talos.model.names[2:])
    rcl_node.create_publisher(type(terrain_to_msg(terrain)), topics.TERRAIN, topics.latched_qos()).publish(
        terrain_to_msg(terrain))
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState

    pub_base = rcl_node.create_publisher(Odometry, topics.BASE_STATE, 10)
    pub_joints = rcl_node.create_publisher(JointState, topics.JOINT_STATES, 10)
    got: list = []
    rcl_node.create_subscription(MarkerArray, topics.MARKERS, got.append, 10)

    def publish_state_and_wait():
        base, joints = state_messages(q, names)
        pub_base.publish(base)
        pub_joints.publish(joints)
        return any(any(m.ns == "robot_links" for m in a.markers) for a in got)

    assert spin_until(rcl_node, publish_state_and_wait, 30.0), (scene.poll(), scene.log_path.read_text())
    last = next(a for a in reversed(got) if any(m.ns == "robot_links" for m in a.markers))
    by_ns = {m.ns: m for m in last.markers}
    assert {"terrain", "robot_links", "robot_joints", "foot_left", "foot_right", "status"} <= set(by_ns)
    assert all(m.header.frame_id == "world" for m in last.markers)
    assert by_ns["terrain"].type == Marker.TRIANGLE_LIST and len(by_ns["terrain"].points) == 6 * len(terrain.surfaces)
    # the robot's joints are where Pinocchio puts them for q: the lowest just above the soles
    joints = np.array([[p.x, p.y, p.z] for p in by_ns["robot_joints"].points])
    assert len(joints) == talos.model.njoints - 1
    assert joints[:, 2].min() == pytest.approx(0.107, abs=0.03) and joints[:, 2].max() > 1.2
    assert by_ns["status"].text.startswith("standing")
    # live: a Foxglove client is advertised the scene channel and gets its messages
    channel, size = asyncio.run(foxglove_client(port))
    assert channel["schemaName"] == "foxglove.SceneUpdate" and size > 1000
    assert scene.poll() is None
    assert processes.stop(scene) == 0
    assert "Traceback" not in scene.log_path.read_text()


def test_a_view_port_in_use_is_refused_by_the_node_and_by_run(processes, tmp_path):
    from ros_helpers import REPO

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        scene = processes.start("scene", [venv_script("lgrhp-scene"), "--ros-args", "-p", f"view_port:={port}"])
        assert scene.wait(timeout=60) == 2
        assert f"cannot serve on 127.0.0.1:{port}" in scene.log_path.read_text()
        import subprocess

        run = subprocess.run([str(REPO / "lgrhp"), "run", "--family", "flat", "--cycles", "1", "--view", "--view-port",
                              str(port), "--output-dir", str(tmp_path / "bags"), "--name", "v"],
                             capture_output=True, text=True, timeout=120)
        assert run.returncode == 2 and f"port {port} is in use" in run.stderr, run.stdout + run.stderr
        assert not (tmp_path / "bags" / "v").exists()  # nothing started, nothing written
