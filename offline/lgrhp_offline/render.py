"""Video of a recorded run (``./lgrhp bag render BAG``): the robot replayed from the bag.

The recorded robot states (/lgrhp/robot_state, the simulator's every control period) pose the
MuJoCo Talos model on the recorded terrain (/lgrhp/terrain), rendered offscreen with MuJoCo's
``Renderer`` (``MUJOCO_GL=egl`` by default: no display needed). Drawn over it, from the bag:
the CoM path planned by the cycle whose step is executing (orange) and its footholds (the
landing of every planned step: discs), the measured contact forces at each foot's centre of
pressure (/lgrhp/foot_wrenches/*, green arrows, 1 m per ``force_scale_n`` newtons): the
primitives of :mod:`lgrhp_sim.scene`, which the live view draws too; and a caption per frame
(cycle, status, compute / budget, simulated time).

Outputs: an MP4 (H.264 through PyAV) and a PNG contact sheet of a few frames. Frames are taken
at ``fps`` in simulated time; the state shown is the last recorded at or before the frame's time.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lgrhp_bags.reader import BagReader
from lgrhp_ros import topics

CAMERAS = ("follow", "side", "top")
ROBOT_ALPHA = 0.7


class RenderError(RuntimeError):
    """The bag cannot be rendered (what is missing), or no OpenGL backend is available."""


@dataclass
class Recording:
    """What a render needs from a bag, frames already picked (``fps`` in simulated time).

    ``frames``: [(t_s, q (nq,) Pinocchio order, {foot: wrench (6,) in its sole frame})];
    ``plans``: [(start_time_s, cycle, Plan)] by start time; ``reports``: {cycle: CycleReport}."""

    terrain: object
    frames: list = field(default_factory=list)
    plans: list = field(default_factory=list)
    reports: dict = field(default_factory=dict)
    truncation_error: str = ""  # non-empty: the bag was cut short and only its complete chunks were read

    def plan_at(self, t_s: float):
        """(cycle, Plan) whose executed step started last at or before ``t_s`` (None before the first)."""
        from lgrhp_sim.scene import executing_plan

        return executing_plan(self.plans, t_s)


def read_recording(bag: str | Path, fps: float) -> Recording:
    """Read a bag in one pass (its messages streamed); raises RenderError naming what is missing."""
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import deserialize_message

    from lgrhp_msgs.msg import CentroidalPlan, CycleReport, RobotState, Terrain
    from lgrhp_ros.conversions import PlanMessageError, plan_from_msg, report_from_msg, stamp_to_s, terrain_from_msg

    reader = BagReader(Path(bag))
    wrench_topics = {t: foot for foot, t in topics.FOOT_WRENCHES.items()}
    wanted = [topics.TERRAIN, topics.ROBOT_STATE, topics.PLAN, topics.CYCLE_REPORT, *wrench_topics]
    terrain, frames, plans, reports = None, [], [], {}
    wrench = {foot: np.zeros(6) for foot in topics.FOOT_WRENCHES}
    period_s = 1.0 / fps
    next_frame_s = None
    for m in reader.messages(topics=wanted, log_time_order=True):
        if m.topic == topics.TERRAIN and terrain is None:
            terrain = terrain_from_msg(deserialize_message(m.data, Terrain))
        elif m.topic == topics.ROBOT_STATE:
            msg = deserialize_message(m.data, RobotState)
            t_s = stamp_to_s(msg.header.stamp)
            if next_frame_s is None:
                next_frame_s = t_s
            if t_s + 1e-9 >= next_frame_s:
                q = np.concatenate([np.asarray(msg.base_pose, dtype=float), np.asarray(msg.joint_position, dtype=float)])
                if q.shape[0] > 7 and np.all(np.isfinite(q)):
                    frames.append((t_s, q, {f: w.copy() for f, w in wrench.items()}))
                next_frame_s += period_s * max(1, int((t_s - next_frame_s) / period_s) + 1)
        elif m.topic == topics.PLAN:
            msg = deserialize_message(m.data, CentroidalPlan)
            try:
                plans.append((stamp_to_s(msg.start_time), int(msg.cycle), plan_from_msg(msg)))
            except PlanMessageError:
                continue  # drawn without that cycle's plan: the caption still says what happened
        elif m.topic == topics.CYCLE_REPORT:
            report = report_from_msg(deserialize_message(m.data, CycleReport))
            reports[report.cycle] = report
        elif m.topic in wrench_topics:
            w = deserialize_message(m.data, WrenchStamped).wrench
            wrench[wrench_topics[m.topic]] = np.array([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z])
    missing = [what for what, ok in (("the terrain (/lgrhp/terrain)", terrain is not None),
                                     ("robot states (/lgrhp/robot_state; a --no-sim run has none)", bool(frames)))
               if not ok]
    if missing:
        raise RenderError(f"{reader.path}: cannot render without {' and '.join(missing)}")
    plans.sort(key=lambda p: p[0])
    return Recording(terrain, frames, plans, reports, reader.truncation_error if reader.truncated else "")


def _no_gl(exc: Exception) -> RenderError:
    backend = os.environ.get("MUJOCO_GL", "")
    return RenderError(
        f"no OpenGL context for offscreen rendering (MUJOCO_GL={backend or 'unset'}): {type(exc).__name__}: {exc}. "
        "Install an EGL driver (Debian/Ubuntu: libegl1, with libgl1-mesa-dri for software rendering) and run with "
        "MUJOCO_GL=egl, or OSMesa (libosmesa6) with MUJOCO_GL=osmesa")


def _mujoco():
    """The mujoco module: with MUJOCO_GL set, importing it loads that GL backend, which fails
    (AttributeError, ImportError, ...) when its library is missing."""
    try:
        import mujoco
    except Exception as exc:  # noqa: BLE001 - the GL errors differ by backend
        raise _no_gl(exc) from None
    return mujoco


def _renderer(model, width: int, height: int):
    """MuJoCo's offscreen renderer, or a RenderError saying which backend to install."""
    try:
        return _mujoco().Renderer(model, height=height, width=width)
    except Exception as exc:  # noqa: BLE001 - the GL errors differ by backend
        raise _no_gl(exc) from None


class SceneDrawer:
    """Poses Talos from a recorded q and renders one frame with the plan and forces drawn in."""

    def __init__(self, recording: Recording, width: int, height: int, camera: str, force_scale_n: float = 1000.0):
        mujoco = _mujoco()
        from lgrhp_sim.simulator import TalosSim

        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r} (expected one of {', '.join(CAMERAS)})")
        self.mj = mujoco
        self.rec = recording
        self.sim = TalosSim(recording.terrain)
        self.model = self.sim.model
        self.model.vis.global_.offwidth = max(int(self.model.vis.global_.offwidth), width)
        self.model.vis.global_.offheight = max(int(self.model.vis.global_.offheight), height)
        m = self.model
        # see-through robot (the planned CoM path runs inside its torso), brighter light
        robot = m.geom_bodyid > 0
        m.geom_rgba[robot, 3] = ROBOT_ALPHA
        used = np.unique(m.geom_matid[robot & (m.geom_matid >= 0)])
        m.mat_rgba[used, 3] = ROBOT_ALPHA
        m.vis.headlight.ambient[:] = 0.35
        m.vis.headlight.diffuse[:] = 0.65
        self.renderer = _renderer(self.model, width, height)
        self._sky = _sky(height, width)
        self.camera = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(self.model, self.camera)
        self.camera_name = camera
        self.force_scale_n = force_scale_n
        xs = np.array([q[0] for _, q, _ in recording.frames])
        self._mid_x = float(0.5 * (xs.min() + xs.max()))
        self._span_x = float(xs.max() - xs.min())
        self._mean_z = float(np.mean([q[2] for _, q, _ in recording.frames]))

    def _place_camera(self, base_w: np.ndarray) -> None:
        cam = self.camera
        if self.camera_name == "follow":
            cam.lookat[:] = [base_w[0], base_w[1], base_w[2] - 0.3]
            cam.distance, cam.azimuth, cam.elevation = 3.4, 60.0, -18.0  # behind, to the robot's right
        elif self.camera_name == "side":  # fixed: the whole walk crosses the image from left to right
            cam.lookat[:] = [self._mid_x, base_w[1], self._mean_z - 0.3]
            cam.distance, cam.azimuth, cam.elevation = max(3.0, 1.4 * self._span_x + 2.0), 90.0, -8.0
        else:
            cam.lookat[:] = [base_w[0], base_w[1], base_w[2] - 0.8]
            cam.distance, cam.azimuth, cam.elevation = 3.0, 90.0, -89.0

    def _add(self, geom_type, size, pos, rgba, mat=None) -> object | None:
        scn = self.renderer.scene
        if scn.ngeom >= scn.maxgeom:
            return None
        g = scn.geoms[scn.ngeom]
        self.mj.mjv_initGeom(g, geom_type, np.asarray(size, dtype=float), np.asarray(pos, dtype=float),
                             np.eye(3).flatten() if mat is None else np.asarray(mat, dtype=float).flatten(),
                             np.asarray(rgba, dtype=np.float32))
        scn.ngeom += 1
        return g

    def _connector(self, geom_type, width: float, a, b, rgba) -> None:
        g = self._add(geom_type, [0, 0, 0], [0, 0, 0], rgba)
        if g is not None:
            self.mj.mjv_connector(g, geom_type, width, np.asarray(a, dtype=float), np.asarray(b, dtype=float))

    def _draw(self, p) -> None:
        """One :class:`lgrhp_sim.scene.Primitive` (the scene the live view draws) as MuJoCo geoms."""
        gt = self.mj.mjtGeom
        if p.kind == "line_strip":
            for a, b in zip(p.points[:-1], p.points[1:]):
                self._connector(gt.mjGEOM_CAPSULE, 0.5 * float(p.size[0]), a, b, p.rgba)
        elif p.kind == "cylinder":  # MuJoCo: radius, half height
            self._add(gt.mjGEOM_CYLINDER, [0.5 * p.size[0], 0.5 * p.size[2], 0.0], p.position, p.rgba, p.rotation)
        elif p.kind == "arrow":
            self._connector(gt.mjGEOM_ARROW, float(p.size[1]) * 0.4, p.points[0], p.points[1], p.rgba)

    def _draw_overlays(self, t_s: float, wrenches: dict) -> None:
        from lgrhp_sim import scene

        current = self.rec.plan_at(t_s)
        prims = scene.plan_primitives(current[1], self.rec.terrain) if current is not None else []
        prims += scene.force_primitives(self.sim.sole_placements(), wrenches, self.force_scale_n)
        for p in prims:
            self._draw(p)

    def caption(self, t_s: float) -> str:
        from lgrhp_sim.scene import status_text

        current = self.rec.plan_at(t_s)
        if current is not None and current[0] not in self.rec.reports:
            return f"t = {t_s:5.2f} s   cycle {current[0]}"
        return f"t = {t_s:5.2f} s   " + status_text(self.rec.reports[current[0]] if current is not None else None)

    def frame(self, t_s: float, q: np.ndarray, wrenches: dict, overlays: bool = True) -> np.ndarray:
        """One RGB frame (height, width, 3) uint8."""
        self.sim.reset(q)
        self._place_camera(q[:3])
        self.renderer.update_scene(self.sim.data, camera=self.camera)
        if overlays:
            self._draw_overlays(t_s, wrenches)
        image = self.renderer.render().copy()
        background = np.all(image == 0, axis=2)  # nothing drawn there (lit surfaces are never pure black)
        image[background] = self._sky[background]
        return _with_caption(image, self.caption(t_s)) if overlays else image

    def close(self) -> None:
        self.renderer.close()


def _sky(height: int, width: int) -> np.ndarray:
    """A light vertical gradient (height, width, 3) uint8 for the empty background."""
    top, bottom = np.array([170, 195, 225]), np.array([235, 240, 245])
    w = np.linspace(0.0, 1.0, height)[:, None]
    rows = (top * (1 - w) + bottom * w).astype(np.uint8)
    return np.repeat(rows[:, None, :], width, axis=1)


def _with_caption(image: np.ndarray, text: str) -> np.ndarray:
    from PIL import Image, ImageDraw, ImageFont

    img = Image.fromarray(image)
    draw = ImageDraw.Draw(img)
    size = max(12, image.shape[0] // 28)
    font = ImageFont.load_default(size=size)
    draw.rectangle([0, 0, image.shape[1], int(size * 1.6)], fill=(0, 0, 0))
    draw.text((8, int(size * 0.25)), text, fill=(255, 255, 255), font=font)
    return np.asarray(img)


def write_mp4(frames, path: Path, fps: float) -> int:
    """Encode RGB frames (an iterable of (H, W, 3) uint8) as H.264; returns the frame count."""
    import av

    path.parent.mkdir(parents=True, exist_ok=True)
    count = 0
    with av.open(str(path), mode="w", format="mp4") as container:
        stream = None
        for image in frames:
            if stream is None:
                stream = container.add_stream("libx264", rate=int(round(fps)))
                stream.height, stream.width = (image.shape[0] // 2) * 2, (image.shape[1] // 2) * 2
                stream.pix_fmt = "yuv420p"
                stream.options = {"crf": "23", "preset": "veryfast"}
            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image[: stream.height, : stream.width]), format="rgb24")
            for packet in stream.encode(frame):
                container.mux(packet)
            count += 1
        if stream is not None:
            for packet in stream.encode():
                container.mux(packet)
    return count


def contact_sheet(images: list[np.ndarray], path: Path, columns: int = 3) -> None:
    from PIL import Image

    h, w = images[0].shape[:2]
    rows = (len(images) + columns - 1) // columns
    sheet = Image.new("RGB", (columns * w, rows * h), (255, 255, 255))
    for i, image in enumerate(images):
        sheet.paste(Image.fromarray(image), ((i % columns) * w, (i // columns) * h))
    path.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(path)


def render(bag: str | Path, out: Path, fps: float = 30.0, camera: str = "follow", width: int = 960, height: int = 540,
           sheet: Path | None = None, sheet_frames: int = 6, progress: bool = True) -> dict:
    """Render a bag to ``out`` (MP4) and ``sheet`` (PNG, default: beside the MP4); returns
    {"frames", "simulated_s", "wall_s", "mp4", "sheet"}."""
    import time

    os.environ.setdefault("MUJOCO_GL", "egl")
    if fps <= 0:
        raise ValueError(f"fps must be positive, got {fps}")
    _mujoco()  # no GL backend: say so before reading the bag
    recording = read_recording(bag, fps)
    drawer = SceneDrawer(recording, width, height, camera)
    sheet = sheet or out.with_suffix(".png")
    picks = set(np.linspace(0, len(recording.frames) - 1, min(sheet_frames, len(recording.frames))).round().astype(int))
    picked: list[np.ndarray] = []
    wall_start = time.perf_counter()

    def images():
        from tqdm import tqdm

        for i, (t_s, q, wrenches) in enumerate(tqdm(recording.frames, desc="frames", unit="frame", disable=not progress)):
            image = drawer.frame(t_s, q, wrenches)
            if i in picks:
                picked.append(image)
            yield image

    partial = out.with_name(out.name + ".part")  # renamed when complete: a failed render leaves nothing
    try:
        count = write_mp4(images(), partial, fps)
        contact_sheet(picked, sheet)
        partial.replace(out)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    finally:
        drawer.close()
    simulated_s = recording.frames[-1][0] - recording.frames[0][0]
    return {"frames": count, "simulated_s": simulated_s, "wall_s": time.perf_counter() - wall_start,
            "mp4": out, "sheet": sheet, "truncated": recording.truncation_error}
