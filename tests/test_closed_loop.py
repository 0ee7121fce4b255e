"""The closed loop through the real graph: MuJoCo Talos (lgrhp-sim) and the whole-body
controller (lgrhp-controller) as separate processes over loopback DDS, with the planner,
terrain and recorder for the walks: each cycle planned from the measured state while the
previous step executes, deadlines enforced in simulated time, the fallback, the exit status."""
from __future__ import annotations

import argparse
import json
import re
import signal
import subprocess
import time

import numpy as np
import pytest
from ros_helpers import REPO, venv_script, wait_for

from lgrhp_ros import topics

LAUNCHER = str(REPO / "ros_ws" / "launch_graph.sh")


def _base_heights(bag) -> tuple[np.ndarray, np.ndarray]:
    """(t, base height) of every recorded robot state (one per control period)."""
    from rclpy.serialization import deserialize_message

    from lgrhp_bags.reader import BagReader
    from lgrhp_msgs.msg import RobotState
    from lgrhp_ros.conversions import stamp_to_s

    msgs = [deserialize_message(m.data, RobotState) for m in BagReader(bag).messages(topics=[topics.ROBOT_STATE])]
    t = np.array([stamp_to_s(m.header.stamp) for m in msgs])
    return t, np.array([m.base_pose[2] for m in msgs])


def test_talos_stands_five_seconds_synchronized(processes, ros_env, tmp_path):
    from lgrhp_core.terrain_gen import generate_terrain

    terrain = tmp_path / "flat.json"
    generate_terrain("flat", 0).save(terrain)
    nodes = {
        "recorder": f"{venv_script('lgrhp-recorder')} --ros-args -p output_dir:={tmp_path / 'bags'} -p bag_name:=stand",
        "sim": (f"{venv_script('lgrhp-sim')} --ros-args -p terrain_file:={terrain} -p mode:=synchronized -p duration_s:=5.0 "
                "-p wait_for_recorder_s:=20.0"),
        "controller": f"{venv_script('lgrhp-controller')} --ros-args -p mode:=synchronized",
    }
    proc = processes.start("launcher", [LAUNCHER, "--run-dir", str(tmp_path / "run"), "--domain-id", ros_env["ROS_DOMAIN_ID"],
                                        *[f"{k}={v}" for k, v in nodes.items()]])
    assert proc.wait(timeout=240) == 0, proc.log_path.read_text()  # the simulator ends the run after 5 s
    t, z = _base_heights(tmp_path / "bags" / "stand")
    assert t[-1] >= 5.0 - 0.0021, "the simulator did not reach 5 s"
    # synchronized: one state per control period, in order (the start state is republished
    # until the first command arrives)
    assert t[0] == 0.0 and np.allclose(np.diff(t[t > 0]), 0.002) and t[t > 0][0] == pytest.approx(0.002)
    assert np.max(np.abs(z - z[0])) < 0.02, f"base height moved by {np.max(np.abs(z - z[0])):.3f} m"


def _run(tmp_path, *extra: str, **popen) -> subprocess.Popen:
    args = [str(REPO / "lgrhp"), "run", "--family", "flat", "--method", "baseline", "--name", "walk",
            "--output-dir", str(tmp_path / "bags"), "--run-dir", str(tmp_path / "run"), *extra]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
                            **popen)


def test_three_step_walk_on_flat_ground_through_the_graph(tmp_path):
    from lgrhp_bags.reader import bag_info
    from lgrhp_core.cycle import EXECUTING, STANDING
    from lgrhp_offline.analysis import bag_report, loop_summary, step_starts, tracking_summary

    # LG-RHP: on time on a busy machine too
    proc = _run(tmp_path, "--method", "lgrhp", "--cycles", "3", "--summary-json", str(tmp_path / "summary.json"))
    try:
        out, _ = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=60)
    assert proc.returncode == 0, out
    bag = tmp_path / "bags" / "walk"
    # the run's domain is named in its first line; the JSON summary says what the text says
    domain = re.search(r"ROS domain id (\d+) \(ROS_DOMAIN_ID=\1", out.splitlines()[0])
    assert domain, out.splitlines()[:2]

    def no_nan(token):
        raise AssertionError(f"{token} in the JSON summary")

    summary_json = json.loads((tmp_path / "summary.json").read_text(), parse_constant=no_nan)
    assert summary_json["schema"] == 1 and summary_json["verdict"] == "succeeded" and summary_json["exit_status"] == 0
    assert summary_json["domain_id"] == int(domain.group(1)) and summary_json["bag"] == str(bag)
    assert summary_json["cycles"] | {"compute_over_budget_mean": 0, "compute_over_budget_max": 0} == {
        "asked": 3, "planned": 3, "online": 3, "timeout": 0, "failed": 0,
        "compute_over_budget_mean": 0, "compute_over_budget_max": 0}
    assert 0 < summary_json["cycles"]["compute_over_budget_max"] < 1
    assert (summary_json["steps_walked"], summary_json["executed_steps"], summary_json["fallbacks"],
            summary_json["fell"]) == (3, 3, 0, False)
    assert 0 < summary_json["tracking"]["com_rms_m"] < 0.03 and summary_json["real_time_factor"] > 0
    assert summary_json["terrain"] == {"family": "flat", "seed": 0} and summary_json["method"] == "lgrhp"
    info = bag_info(bag)
    assert not info.truncated
    assert info.topics["/lgrhp/plan"].count == 3 and info.topics["/lgrhp/cycle_report"].count == 3
    # the receding-horizon loop: a standing start, then each step starts at its cycle's deadline
    # with a plan that was ready by then, and asks for the next cycle
    steps = step_starts(bag)
    assert [(s.mode, s.executed_cycle, s.plan_cycle) for s in steps] == [
        (STANDING, -1, 0), (EXECUTING, 0, 1), (EXECUTING, 1, 2), (EXECUTING, 2, -1)]
    loop = loop_summary(bag)
    assert loop["on_time"] == 3 and loop["executed"] == 3 and not loop["fallbacks"]
    for row, nxt in zip(loop["cycles"], steps[1:]):
        assert row["executed"] and row["ready_time_s"] <= row["deadline_s"]
        assert nxt.stamp_s - row["deadline_s"] == pytest.approx(0.001, abs=0.0011)  # the first tick at or after it
    for prev, nxt in zip(steps, steps[1:]):
        assert nxt.stamp_s == pytest.approx(prev.deadline_s, abs=0.0021)
    assert info.topics["/lgrhp/robot_state"].count > 1000  # every 2 ms
    assert info.topics["/lgrhp/joint_states"].count > 100   # every 20 ms
    summary = tracking_summary(bag)
    assert summary["steps_walked"] == 3 and not summary["fell"], summary
    assert summary["com_rms_m"] < 0.03
    assert all(err < 0.03 for _, err in summary["landing_errors_m"])
    text = bag_report(bag, tmp_path / "report")
    assert "steps walked: 3" in text and (tmp_path / "report" / "com_tracking.png").stat().st_size > 10000
    # the contact margins of every executed step, planned and measured, and their plots
    from lgrhp_offline.contact_margins import margin_minima, step_margins

    margins = step_margins(bag)
    assert [m.cycle for m in margins] == [0, 1, 2]
    for m in margins:
        assert m.planned_cop_margin_m >= -1e-9  # the plan's CoP never leaves the sole
        assert np.isfinite(m.measured_cop_margin_m) and m.measured_cop_margin_m <= np.min([0.105, 0.065])
        assert 0 <= m.planned_friction_use < 1
        # flat ground: far from sliding but for single samples in double support after a landing
        # (both feet at once: an internal force of the two stance feet, 20 ms)
        uses = np.concatenate([m.measured[f].friction_ratio for f in (0, 1)]) / 0.5
        assert np.mean(uses < 1) > 0.97 and np.median(uses) < 0.3, np.sort(uses)[-5:]
        assert {len(m.planned[f].t) for f in (0, 1)} != {0}  # some loaded knots
    assert "## Contact margins" in text and f"{1000 * margin_minima(margins)['planned_cop_margin_m']:.1f}" in text
    for png in ("cop_per_step.png", "friction_use.png"):
        assert (tmp_path / "report" / png).stat().st_size > 10000
    assert "robot fell: no" in out
    # the recorded plans walked again in one process (./lgrhp bag replay): no fall, every step
    # started, and the diagnostics say where each joint and foot stand
    from lgrhp_offline.physics import replay

    lines = []
    result = replay(bag, from_s=2.0, every_s=0.5, log=lines.append)
    assert result.fell_at_s is None and result.steps == 3, result.lines[-5:]
    assert lines == result.lines and len(lines) >= 8
    assert all("nearest limit" in line and "measured" in line and "QP" in line for line in lines), lines
    check_the_video_shows_talos_walking(bag, tmp_path / "video")


def check_the_video_shows_talos_walking(bag, out_dir):
    """./lgrhp bag render on the walk's bag: the MP4 decodes (PyAV) to a frame per 0.1 s simulated,
    and, seen by the fixed side camera, the robot's pixels (those that differ from the frames'
    per-pixel median, the background the robot walks past) move along the walk."""
    import av
    from PIL import Image

    mp4, sheet = out_dir / "walk.mp4", out_dir / "walk.png"
    run = subprocess.run([str(REPO / "lgrhp"), "bag", "render", str(bag), "--out", str(mp4), "--sheet", str(sheet),
                          "--fps", "10", "--camera", "side", "--width", "320", "--height", "180"],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    with av.open(str(mp4)) as container:
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    simulated_s = float(re.search(r"([\d.]+) s simulated", run.stdout).group(1))  # the robot states' time span
    assert simulated_s > 5.0 and abs(len(frames) - (10 * simulated_s + 1)) <= 2 and frames[0].shape == (180, 320, 3)
    video = np.stack(frames).astype(float)[:, 20:]  # below the caption
    background = np.median(video, axis=0)
    columns = []
    for frame in video:
        mask = np.abs(frame - background).sum(axis=2) > 60
        columns.append(np.nonzero(mask)[1].mean() if mask.sum() > 30 else np.nan)
    first, last = np.nanmean(columns[:5]), np.nanmean(columns[-5:])
    assert last - first > 15, (first, last)  # the side camera looks along +y: +x is to the right
    assert Image.open(sheet).size == (3 * 320, 2 * 180)
    # a copy cut short (a recorder killed mid-run): what its complete chunks hold, and it says so
    cut = out_dir / "cut" / "cut_0.mcap"
    cut.parent.mkdir()
    data = next(bag.glob("*.mcap")).read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.6)])
    run = subprocess.run([str(REPO / "lgrhp"), "bag", "render", str(cut), "--out", str(out_dir / "cut.mp4"), "--fps", "5",
                          "--width", "160", "--height", "90"], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0 and "TRUNCATED" in run.stdout, run.stdout + run.stderr
    cut_frames = int(re.search(r"\((\d+) frames", run.stdout).group(1))
    assert 0 < cut_frames < len(frames) / 2 + 2
def _communicate(proc, timeout_s=600) -> str:
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=60)
    return out


def test_a_push_moves_the_next_start_by_the_measured_amount(tmp_path):
    """A lateral push on the base just before step 1 starts: the cycle planned from that step
    start (cycle 2) starts off plan 1's end by the deviation measured then, as the controller's CoM
    feedback will have left it at step 1's end, and Talos walks on."""
    from rclpy.serialization import deserialize_message

    from lgrhp_bags.reader import BagReader
    from lgrhp_core.cycle import EXECUTING
    from lgrhp_msgs.msg import CentroidalPlan, CycleStart
    from lgrhp_offline.analysis import step_starts, tracking_summary
    from lgrhp_planner.online import propagated_deviation
    from lgrhp_ros.conversions import cycle_start_from_msg, plan_from_msg

    # LG-RHP: its cycles take a tenth of their budget, so the steps start on time even on a busy machine
    proc = _run(tmp_path, "--method", "lgrhp", "--cycles", "4", "--push-at", "3.3", "--push-force", "0", "100", "0")
    out = _communicate(proc)
    assert proc.returncode == 0 and "run succeeded" in out, out
    assert "push of [0.0, 100.0, 0.0] N" in (tmp_path / "run" / "logs" / "sim.log").read_text()
    bag = tmp_path / "bags" / "walk"
    reader = BagReader(bag)
    plans = {m.cycle: plan_from_msg(m) for m in (deserialize_message(x.data, CentroidalPlan)
                                                 for x in reader.messages(topics=[topics.PLAN]))}
    starts = {s.cycle: s for s in (cycle_start_from_msg(deserialize_message(x.data, CycleStart))
                                   for x in reader.messages(topics=[topics.CYCLE_START]))}
    steps = [s for s in step_starts(bag) if s.mode == EXECUTING]
    assert [s.executed_cycle for s in steps] == [0, 1, 2, 3]
    pushed = steps[1]
    assert 3.3 + 0.1 <= pushed.stamp_s < 3.7, "the push must end shortly before step 1 starts"
    plan1 = plans[1]
    deviation = pushed.measured_x[0:6] - plan1.state(0)[0:6]
    assert deviation[1] > 0.003, f"the push did not show in the measured state: {deviation}"
    start2 = starts[2]
    assert start2.stamp_s == pytest.approx(pushed.stamp_s) and start2.deviation_scale > 0.5
    moved = start2.x0[0:6] - plan1.state(plan1.executed_end_knot)[0:6]
    carried = propagated_deviation(deviation, plan1.executed_duration_s)  # what the controller's CoM PD leaves
    np.testing.assert_allclose(moved, start2.deviation_scale * carried, atol=1e-9)
    np.testing.assert_allclose(plans[2].state(0)[0:6], start2.x0[0:6], atol=1e-6)  # planned from it
    summary = tracking_summary(bag)
    assert summary["steps_walked"] == 4 and not summary["fell"]


def test_a_fall_is_the_run_s_verdict_in_text_json_and_exit_status(tmp_path):
    """A push Talos cannot take (800 N sideways for 0.1 s while it walks): the controller stops on
    its fall criterion, and the summary, its JSON and the exit status all say the robot fell."""
    summary_path = tmp_path / "summary.json"
    proc = _run(tmp_path, "--method", "lgrhp", "--cycles", "4", "--push-at", "2.0", "--push-force", "0", "800", "0",
                "--summary-json", str(summary_path))
    out = _communicate(proc)
    assert proc.returncode == 1, out
    assert "the robot fell (CoM" in (tmp_path / "run" / "logs" / "controller.log").read_text()
    assert "robot fell: YES" in out and "run FAILED: the robot fell" in out, out
    assert "nan" not in out.split("robot fell: YES")[1].split("\n")[0], out  # no "real-time factor nan"
    summary = json.loads(summary_path.read_text())
    assert summary["verdict"] == "failed" and summary["fell"] is True and summary["exit_status"] == 1
    assert "the robot fell" in summary["problems"] and summary["steps_walked"] < 4
    assert summary["tracking"]["com_max_m"] > 0.2  # the fall's own sample reached the bag


@pytest.mark.alone  # a solve stopped within 50 ms of its deadline: not beside another graph
def test_missed_deadlines_fall_back_and_fail_the_run(processes, ros_env, tmp_path):
    """Cycle 0 gets 0.1 s while the robot stands (the controller's standing_budget_s), far less than the
    1-step-PH baseline needs: every attempt is stopped at its deadline, the robot stands (a late
    plan is never executed), the cycle is planned again from the standing state, and after the
    third attempt the episode has failed and the run's verdict says so."""
    from lgrhp_cli.__main__ import run_verdict
    from lgrhp_core.cycle import EXECUTING, FALLBACK, STANDING
    from lgrhp_offline.analysis import loop_summary, step_starts, tracking_summary

    sim_time = "-p use_sim_time:=true"
    nodes = {
        "recorder": f"{venv_script('lgrhp-recorder')} --ros-args -p output_dir:={tmp_path / 'bags'} -p bag_name:=miss",
        "terrain": f"{venv_script('lgrhp-terrain')} --ros-args -p family:=flat {sim_time}",
        "planner": f"{venv_script('lgrhp-planner')} --ros-args -p method:=baseline -p prediction_steps:=1 "
                   f"-p wait_for_subscribers_s:=10.0 {sim_time}",
        "sim": f"{venv_script('lgrhp-sim')} --ros-args -p wait_for_recorder_s:=20.0",
        "controller": f"{venv_script('lgrhp-controller')} --ros-args -p expected_cycles:=2 -p standing_budget_s:=0.1 "
                      f"-p fallback_stand_s:=0.5",
    }
    proc = processes.start("launcher", [LAUNCHER, "--run-dir", str(tmp_path / "run"), "--domain-id", ros_env["ROS_DOMAIN_ID"],
                                        *[f"{k}={v}" for k, v in nodes.items()]])
    assert proc.wait(timeout=300) == 0, proc.log_path.read_text()  # the controller ends the run
    bag = tmp_path / "bags" / "miss"
    loop = loop_summary(bag)
    assert loop["executed"] == 0 and loop["timeouts"] == loop["planned"] == 3, loop
    steps = step_starts(bag)
    assert [s.mode for s in steps] == [STANDING, FALLBACK, STANDING, FALLBACK, STANDING, FALLBACK]
    assert all("TIMEOUT" in s.reason for s in steps if s.mode == FALLBACK)
    assert not any(s.mode == EXECUTING for s in steps)
    for row in loop["cycles"]:  # each solve stopped by its deadline (the compute time is charged)
        assert row["status"] == "TIMEOUT" and row["compute_s"] <= row["budget_s"] + 0.05 and row["budget_s"] == pytest.approx(0.1)
    assert not tracking_summary(bag)["fell"]
    assert "cycle 0 had no valid plan at 3 step starts in a row" in (tmp_path / "run" / "logs" / "controller.log").read_text()
    problems = run_verdict(argparse.Namespace(no_sim=False), bag, 2, 0)
    assert problems == ["the episode failed: walked 0 of 2 steps"]


def test_killing_a_node_mid_run_stops_the_graph(tmp_path):
    from lgrhp_bags.reader import bag_info

    proc = _run(tmp_path, "--cycles", "10")
    lines: list[str] = []
    try:
        pid = None
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and pid is None:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            m = re.search(r"started controller \(pid (\d+)\)", line)
            pid = int(m.group(1)) if m else None
        assert pid is not None, "".join(lines)
        log = tmp_path / "run" / "logs" / "sim.log"
        wait_for(lambda: log.exists() and "first command received" in log.read_text(), 240, what="the simulation to start")
        time.sleep(2.0)
        import os

        os.killpg(pid, signal.SIGKILL)
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=60)
    out = "".join(lines) + out
    assert proc.returncode == 1, out
    assert re.search(r"node 'controller'.*(failed|exit|killed|status)", out), out
    info = bag_info(tmp_path / "bags" / "walk")
    assert not info.truncated and info.topics["/lgrhp/joint_states"].count > 0
