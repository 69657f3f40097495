"""Test-only node: echoes every icub_grasp_interfaces message, service and action.

Each message type T arriving on /echo_in/T is republished unchanged on /echo_out/T;
the services and actions answer with what they were sent, so that a test checks
that every interface crosses a process boundary intact.
"""

import time

from icub_grasp_interfaces.action import ExecuteGrasp, PlanGrasp
from icub_grasp_interfaces.msg import (ContactState, FingerContact, ObjectPoses, SceneObject,
                                       TactileArray)
from icub_grasp_interfaces.srv import SaveSnapshot, SetScene
from icub_node_runner import run_node
from rclpy.action import ActionServer
from rclpy.node import Node

MESSAGE_TYPES = (TactileArray, FingerContact, ContactState, SceneObject, ObjectPoses)


class InterfaceEchoNode(Node):
    """Republishes messages and answers services and actions with their requests."""

    def __init__(self):
        super().__init__('interface_echo')
        self._relays = []
        for msg_type in MESSAGE_TYPES:
            publisher = self.create_publisher(msg_type, f'/echo_out/{msg_type.__name__}', 10)
            self._relays.append(self.create_subscription(
                msg_type, f'/echo_in/{msg_type.__name__}', publisher.publish, 10))
        self.create_service(SetScene, '/echo/set_scene', self._set_scene)
        self.create_service(SaveSnapshot, '/echo/save_snapshot', self._save_snapshot)
        ActionServer(self, PlanGrasp, '/echo/plan_grasp', self._plan_grasp)
        ActionServer(self, ExecuteGrasp, '/echo/execute_grasp', self._execute_grasp)
        self.get_logger().info('interface echo ready')

    def _set_scene(self, request, response):
        response.success = bool(request.objects)
        response.message = ','.join(obj.id for obj in request.objects)
        return response

    def _save_snapshot(self, request, response):
        response.success = request.width > 0 and request.height > 0
        response.message = f'{request.path}:{request.camera}'
        return response

    def _plan_grasp(self, goal_handle):
        goal = goal_handle.request
        for generation in range(2):
            goal_handle.publish_feedback(PlanGrasp.Feedback(
                generation=generation, evaluations=8 * (generation + 1)))
            time.sleep(0.05)
        goal_handle.succeed()
        return PlanGrasp.Result(
            error_code=PlanGrasp.Result.SUCCESS, error_msg=goal.object_id,
            finger_names=list(goal.finger_names), sample_offsets=list(goal.grasp_points),
            required_piope=goal.required_piope)

    def _execute_grasp(self, goal_handle):
        goal = goal_handle.request
        goal_handle.publish_feedback(ExecuteGrasp.Feedback(phase=ExecuteGrasp.Feedback.TOUCH))
        goal_handle.succeed()
        return ExecuteGrasp.Result(
            success=True, message=','.join(goal.trajectory.joint_names),
            final_phase=ExecuteGrasp.Feedback.HOLD, forces=[goal.hardness])


def main():
    run_node(InterfaceEchoNode)


if __name__ == '__main__':
    main()
