"""A minimal PlanManipulation server for the two-process smoke test: it validates the requested
built-in scene through the core and answers with its object count (no planning)."""
import rclpy
from rclpy.node import Node
from segman_msgs.srv import PlanManipulation

from segman_ros.core.errors import PlanningError
from segman_ros.core.scene import load_builtin_scene


class SmokeServer(Node):
    def __init__(self):
        super().__init__("segman_smoke_server")
        self.create_service(PlanManipulation, "~/plan", self.on_plan)

    def on_plan(self, request, response):
        response.seed = request.seed
        try:
            scene = load_builtin_scene(request.scene_name)
        except PlanningError as exc:
            response.error_code, response.error_msg = int(exc.code), exc.message
            return response
        response.success = True
        response.error_msg = f"{scene.name}: {len(scene.objects)} objects"
        return response


def main():
    rclpy.init()
    node = SmokeServer()
    print("ready", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
