"""Calls the smoke server once per scene name given on the command line; prints one line each."""
import sys

import rclpy
from segman_msgs.srv import PlanManipulation


def main():
    rclpy.init()
    node = rclpy.create_node("segman_smoke_client")
    client = node.create_client(PlanManipulation, "/segman_smoke_server/plan")
    if not client.wait_for_service(timeout_sec=30.0):
        print("no service", flush=True)
        sys.exit(3)
    for name in sys.argv[1:]:
        future = client.call_async(PlanManipulation.Request(scene_name=name, seed=7))
        rclpy.spin_until_future_complete(node, future, timeout_sec=30.0)
        r = future.result()
        print(f"{name} {r.success} {r.error_code} {r.seed} {r.error_msg}", flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
