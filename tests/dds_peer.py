"""A helper process for the DDS tests: publishes or echoes lgrhp_msgs messages.

  python dds_peer.py publish TOPIC N   publish N CycleReports (cycle 0..N-1) once subscribed
  python dds_peer.py echo TOPIC N      print the cycle of N received CycleReports, then exit
"""
import sys
import time

import rclpy

from lgrhp_msgs.msg import CycleReport


def main() -> int:
    mode, topic, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
    rclpy.init()
    node = rclpy.create_node(f"dds_peer_{mode}")
    try:
        if mode == "publish":
            pub = node.create_publisher(CycleReport, topic, 10)
            end = time.monotonic() + 30
            while pub.get_subscription_count() == 0 and time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
            for i in range(n):
                pub.publish(CycleReport(cycle=i, status=CycleReport.TIMEOUT, solver_status=f"cycle {i}"))
                rclpy.spin_once(node, timeout_sec=0.02)
            time.sleep(0.5)
            return 0
        got = []
        node.create_subscription(CycleReport, topic, lambda m: got.append(m), 10)
        end = time.monotonic() + 30
        while len(got) < n and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        for m in got:
            print(m.cycle, m.status, m.solver_status, flush=True)
        return 0 if len(got) >= n else 1
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
