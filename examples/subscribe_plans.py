"""Subscribe to a running graph's plans and cycle reports with a plain rclpy node of your own.

Start a graph, note the domain id it prints on its first line, and run this beside it in the
project's environment with the same domain id (discovery is loopback-only, as the graph's). It
hears the plans published after it joined:

    ./lgrhp run --sim-mode realtime --cycles 10          # prints "ROS domain id 42 (...)"
    ROS_DOMAIN_ID=42 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
        .venv/bin/python examples/subscribe_plans.py

or fix the domain yourself: ``./lgrhp run --domain-id 42`` and ``--domain-id 42`` here.
Each plan prints its cycle, method, start time and footholds; each cycle report its status and
how much of its time budget it used. ``--count N`` stops after N plans.
"""
from __future__ import annotations

import argparse
import os
import sys

import rclpy
from rclpy.node import Node

from lgrhp_msgs.msg import CentroidalPlan, CycleReport  # the graph's own message types (lgrhp_msgs/msg)
from lgrhp_ros import topics  # topic names and QoS profiles: the one place they are defined

STATUS = {CycleReport.ONLINE: "ONLINE", CycleReport.TIMEOUT: "TIMEOUT", CycleReport.FAILED: "FAILED"}
FOOT = {CycleReport.LEFT: "left", CycleReport.RIGHT: "right"}


class PlanPrinter(Node):
    def __init__(self, count: int | None) -> None:
        super().__init__("plan_printer")
        self.count, self.plans = count, 0
        # the planner publishes plans and reports reliably and volatile (ROS's default profile, a
        # queue of 10): a subscriber gets those published after it joined, so start it first
        self.create_subscription(CentroidalPlan, topics.PLAN, self.on_plan, 10)
        self.create_subscription(CycleReport, topics.CYCLE_REPORT, self.on_report, 10)

    def on_plan(self, plan: CentroidalPlan) -> None:
        start_s = plan.start_time.sec + 1e-9 * plan.start_time.nanosec  # simulated time
        # foot_pos_w: the two start feet, then one landing per planned step; foot_ids says whose
        landings = ", ".join(f"{FOOT[f]} ({p.x:.3f}, {p.y:.3f}, {p.z:.3f})"
                             for f, p in zip(plan.foot_ids[2:], plan.foot_pos_w[2:]))
        print(f"plan   cycle {plan.cycle}: {plan.method}, {plan.num_steps} step(s), starts at t = {start_s:.3f} s, "
              f"{FOOT[plan.swing_foot]} foot swings, lands at {landings}", flush=True)
        self.plans += 1

    def on_report(self, report: CycleReport) -> None:
        used = report.total_time_s / report.time_budget_s if report.time_budget_s > 0 else float("nan")
        print(f"report cycle {report.cycle}: {STATUS.get(report.status, report.status)}, "
              f"{report.solver_status}, {report.iterations} iterations, {100 * used:.0f}% of its "
              f"{report.time_budget_s:.2f} s budget" + (f": {report.message}" if report.message else ""), flush=True)

    def done(self) -> bool:
        return self.count is not None and self.plans >= self.count


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--domain-id", type=int, help="the graph's ROS domain id (default: $ROS_DOMAIN_ID)")
    parser.add_argument("--count", type=int, help="stop after this many plans")
    args = parser.parse_args()
    if args.domain_id is not None:  # must be set before rclpy starts
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # never beyond this machine
    print(f"listening on ROS domain {os.environ.get('ROS_DOMAIN_ID', '0')}", flush=True)
    rclpy.init()
    node = PlanPrinter(args.count)
    try:
        while rclpy.ok() and not node.done():
            rclpy.spin_once(node, timeout_sec=0.5)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
