from geometry_msgs.msg import Point
from icub_grasp_interfaces.action import PlanGrasp
from icub_grasp_interfaces.msg import SceneObject
from icub_grasp_planner.objects import preset
import numpy as np
import pytest

from icub_grasp_demos.grasping import estimate_for_offset, grasp_palm_pose, \
    nominal_object_in_palm, object_size, offset_in_world, Plan, scene_object
from icub_grasp_demos.poses import yaw_pose


def test_scene_objects_of_the_presets():
    cube = scene_object('cube', preset('cube'), yaw_pose([0.01, 0.02, 0.015]))
    assert cube.shape == SceneObject.BOX
    assert (cube.size.x, cube.size.y, cube.size.z) == (0.03, 0.03, 0.03)
    assert (cube.pose.position.x, cube.pose.position.y) == (0.01, 0.02)
    block = scene_object('hanoi_4', preset('hanoi_4'), yaw_pose([0.0, 0.0, 0.015]))
    assert block.shape == SceneObject.OCTAGONAL_PRISM
    assert (block.size.x, block.size.z) == (0.052, 0.03)
    assert object_size(preset('octagon')) == 0.04


@pytest.mark.parametrize('name', ['cube', 'octagon', 'hanoi_4'])
def test_palm_pose_puts_the_object_at_its_nominal_pose(name):
    block = preset(name)
    estimated = yaw_pose([0.01, -0.02, block.height / 2])
    palm = grasp_palm_pose(block, estimated)
    position, quaternion = block.palm_pose(estimated.position, estimated.quaternion)
    np.testing.assert_allclose(palm.position, position, atol=1e-9)
    assert abs(np.dot(palm.quaternion, quaternion)) == pytest.approx(1.0)
    assert palm.position[2] > block.height       # above the object
    in_palm = palm.inverse().compose(estimated)
    np.testing.assert_allclose(in_palm.position, nominal_object_in_palm(block).position)


def test_offsets_move_the_estimate_not_the_object():
    cube = preset('cube')
    true_pose = yaw_pose([0.0, 0.0, 0.015])
    offset = np.array([0.006, -0.004, 0.0])
    estimated = estimate_for_offset(cube, true_pose, offset)
    palm = grasp_palm_pose(cube, estimated)
    seen = palm.inverse().compose(true_pose).position - nominal_object_in_palm(cube).position
    np.testing.assert_allclose(seen, offset, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(offset_in_world(cube, true_pose, offset)),
                               np.linalg.norm(offset))


def test_predicted_contacts_of_the_nearest_sample():
    result = PlanGrasp.Result(finger_names=['thumb', 'index', 'middle'])
    result.sample_offsets = [Point(), Point(x=0.006)]
    result.sample_contacts = [Point(x=float(i)) for i in range(6)]
    plan = Plan(preset('cube'), result, 1.0, False)
    np.testing.assert_allclose(plan.sample_contacts([0.005, 0.0, 0.0])[:, 0], [3, 4, 5])
    np.testing.assert_allclose(plan.sample_contacts([0.0, 0.001, 0.0])[:, 0], [0, 1, 2])


def test_offset_to_gives_the_distance_and_the_turn_between_two_poses():
    start = yaw_pose([0.0, 0.0, 0.1], 0.2)
    distance, turn = start.offset_to(yaw_pose([0.03, 0.04, 0.1], -0.3))
    assert distance == pytest.approx(0.05)
    assert turn == pytest.approx(0.5)
    assert start.offset_to(start) == pytest.approx((0.0, 0.0))
