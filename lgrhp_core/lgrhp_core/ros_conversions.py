"""lgrhp_msgs <-> core types. Imports the ROS message modules on first use only."""
from __future__ import annotations

import numpy as np

from lgrhp_core.terrain import ContactSurface, Terrain, TerrainError, TERRAIN_FORMAT_VERSION


def point(p) -> "object":
    from geometry_msgs.msg import Point

    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def vector3(v) -> "object":
    from geometry_msgs.msg import Vector3

    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def xyz(msg) -> np.ndarray:
    """A Point or Vector3 message as a (3,) array."""
    return np.array([msg.x, msg.y, msg.z], dtype=float)


def surface_to_msg(surface: ContactSurface):
    from lgrhp_msgs.msg import ContactSurface as ContactSurfaceMsg

    return ContactSurfaceMsg(
        id=surface.surface_id,
        vertices_w=[point(v) for v in surface.vertices_w],
        normal_w=vector3(surface.normal_w),
        offset_m=surface.offset_m,
        slope_deg=surface.slope_deg,
    )


def terrain_to_msg(terrain: Terrain, stamp=None):
    from lgrhp_msgs.msg import Terrain as TerrainMsg

    msg = TerrainMsg()
    msg.header.frame_id = "world"
    if stamp is not None:
        msg.header.stamp = stamp
    msg.format_version = TERRAIN_FORMAT_VERSION
    msg.name = terrain.name
    msg.family = terrain.family
    msg.seed = int(terrain.seed)
    msg.episode_steps = int(terrain.episode_steps)
    msg.surfaces = [surface_to_msg(s) for s in terrain.surfaces]
    msg.sequence_surface_ids = [int(sid) for _, sid in terrain.sequence]
    msg.sequence_feet = [int(f) for f, _ in terrain.sequence]
    msg.goal_com_pos_w = point(terrain.goal_com_pos_w)
    return msg


def terrain_from_msg(msg) -> Terrain:
    """Rebuild and validate a Terrain; raises TerrainError naming the fault."""
    if len(msg.sequence_surface_ids) != len(msg.sequence_feet):
        raise TerrainError(
            f"terrain message: {len(msg.sequence_surface_ids)} sequence surfaces but {len(msg.sequence_feet)} sequence feet")
    surfaces = [ContactSurface(np.array([xyz(v) for v in s.vertices_w]), int(s.id)) for s in msg.surfaces]
    return Terrain(
        surfaces=surfaces,
        sequence=[(int(f), int(sid)) for f, sid in zip(msg.sequence_feet, msg.sequence_surface_ids)],
        goal_com_pos_w=xyz(msg.goal_com_pos_w),
        name=msg.name,
        family=msg.family,
        seed=int(msg.seed),
        episode_steps=int(msg.episode_steps),
    )
