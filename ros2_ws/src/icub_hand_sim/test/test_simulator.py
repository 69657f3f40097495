"""HandSimulator API: commands, rate limits, the stand-in arm, scenes, reset, rendering."""

import numpy as np
import pytest
import trimesh

from icub_hand_sim.arm_motion import travel_time
from icub_hand_sim.scene import cube, octagon, SceneObjectSpec, STANDARD_SCENES
from icub_hand_sim.simulator import HandSimulator, SimConfig


@pytest.fixture
def sim(hand):
    return HandSimulator(hand, SimConfig(seed=5))


def test_wrong_length_command_is_refused_and_old_targets_stay(sim):
    before = sim.motor_targets()
    with pytest.raises(ValueError, match='expected 8 motor values .*, got 3'):
        sim.set_motor_targets([0.1, 0.2, 0.3])
    np.testing.assert_array_equal(sim.motor_targets(), before)


def test_non_finite_command_is_refused(sim):
    command = np.zeros(8)
    command[3] = np.nan
    with pytest.raises(ValueError, match='non-finite motor values for r_thumb_distal'):
        sim.set_motor_targets(command)


def test_out_of_range_command_is_clipped_and_named(sim):
    command = np.zeros(8)
    command[5] = 10.0
    assert sim.set_motor_targets(command) == ['r_index_distal']
    assert sim.motor_targets()[5] == sim.motor_upper[5]


def test_set_points_are_rate_limited(sim):
    sim.step_control_period(sim.motor_upper)
    step = sim.max_velocity * sim.config.control_period
    np.testing.assert_allclose(sim.motor_setpoints(), sim.motor_lower + step, rtol=1e-9)


def test_position_command_moves_the_motors(sim):
    target = sim.motor_lower + 0.3
    for _ in range(50):
        sim.step_control_period(target)
    np.testing.assert_allclose(sim.motor_positions(), target, atol=0.02)


@pytest.mark.parametrize('every, announced', [
    (1, [0.002 * k for k in range(1, 11)]),        # /clock every physics step
    (10, [0.02]),                                  # once per control period
    (4, [0.008, 0.016, 0.02]),                     # never past the period's end
])
def test_the_step_callback_announces_a_time_before_the_steps_that_reach_it(
        sim, every, announced):
    calls = []
    sim.step_control_period(step_callback=lambda t: calls.append((t, sim.time)),
                            callback_every=every)
    np.testing.assert_allclose([t for t, _ in calls], announced, atol=1e-12)
    # At each call the physics is still where the previous call's steps left it.
    np.testing.assert_allclose([now for _, now in calls],
                               [0.0] + [t for t, _ in calls[:-1]], atol=1e-12)
    assert sim.time == pytest.approx(0.02)


def test_base_moves_with_bounded_speed_and_acceleration_to_the_target(hand):
    sim = HandSimulator(hand, SimConfig(base_linear_speed=0.1, base_linear_acceleration=1.0))
    start, _ = sim.base_pose()
    goal = start + np.array([0.05, 0.0, -0.02])
    assert np.all(sim.set_base_target(goal, (1.0, 0.0, 0.0, 0.0)) == 0.0)
    distance = float(np.linalg.norm(goal - start))
    positions = [start]
    for _ in range(int(travel_time(distance, 0.1, 1.0) / 0.02) + 5):
        sim.step_control_period()
        positions.append(sim.base_pose()[0])
    speeds = np.linalg.norm(np.diff(positions, axis=0), axis=1) / 0.02
    assert speeds.max() <= 0.1 + 2e-3
    # From rest: the first period covers a * t^2 / 2 = 0.2 mm, not 0.1 m/s * 20 ms = 2 mm.
    assert speeds[0] * 0.02 < 0.5e-3
    assert np.all(np.abs(np.diff(speeds)) <= 1.0 * 0.02 + 5e-3)
    np.testing.assert_allclose(positions[-1], goal, atol=5e-4)
    # It has arrived by the profile's travel time (plus a period for the weld to follow).
    arrived = np.flatnonzero(np.linalg.norm(np.array(positions) - goal, axis=1) < 1e-3)[0]
    assert arrived * 0.02 <= travel_time(distance, 0.1, 1.0) + 0.04


def test_base_rotates_at_bounded_speed(hand):
    sim = HandSimulator(hand, SimConfig(base_angular_speed=1.0))
    half = np.sqrt(0.5)
    sim.set_base_target(sim.base_pose()[0], (half, half, 0.0, 0.0))   # 90 deg about z
    for _ in range(100):
        sim.step_control_period()
    np.testing.assert_allclose(np.abs(np.dot(sim.base_pose()[1], (half, half, 0.0, 0.0))),
                               1.0, atol=1e-4)


def test_position_error_is_seeded_and_bounded(hand):
    config = SimConfig(seed=9, position_error=(0.01, 0.005, 0.0))
    errors = [HandSimulator(hand, config).set_base_target((0.0, 0.0, 0.1), (1, 0, 0, 0))
              for _ in range(2)]
    np.testing.assert_array_equal(errors[0], errors[1])
    assert np.all(np.abs(errors[0]) <= (0.01, 0.005, 0.0)) and np.any(errors[0] != 0.0)
    sim = HandSimulator(hand, config)
    error = sim.set_base_target((0.0, 0.0, 0.1), (1, 0, 0, 0))
    np.testing.assert_allclose(sim.base_target()[0], np.array([0.0, 0.0, 0.1]) + error)


@pytest.mark.parametrize('position, quat, message', [
    ((0.0, np.nan, 0.1), (1, 0, 0, 0), 'base target position must be 3 finite numbers'),
    ((0.0, 0.0, 0.1), (0, 0, 0, 0), 'base target orientation must be a non-zero'),
])
def test_bad_base_target_is_refused(sim, position, quat, message):
    with pytest.raises(ValueError, match=message):
        sim.set_base_target(position, quat)


def test_objects_get_wood_mass_and_their_pose(sim):
    sim.set_objects([cube((0.1, 0.05, None)), octagon((-0.1, 0.0, None))])
    body = sim.model.body('cube')
    assert body.mass[0] == pytest.approx(500.0 * 0.03 ** 3)
    for _ in range(10):
        sim.step_control_period()
    poses = sim.object_poses()
    assert list(poses) == ['cube', 'octagon']
    np.testing.assert_allclose(poses['cube'][0], (0.1, 0.05, 0.015), atol=5e-4)
    np.testing.assert_allclose(poses['octagon'][1], (0.0, 0.0, 0.0, 1.0), atol=1e-4)


def test_given_mass_and_friction_are_used(sim):
    sim.set_objects([SceneObjectSpec('heavy', 'box', (0.02, 0.02, 0.02), (0.0, 0.0, 0.01),
                                     mass=0.2, friction=0.9)])
    assert sim.model.body('heavy').mass[0] == pytest.approx(0.2)
    assert sim.model.geom('heavy').friction[0] == pytest.approx(0.9)


def test_mesh_object_loads_through_trimesh(sim, tmp_path):
    path = tmp_path / 'box.stl'
    trimesh.creation.box((0.02, 0.03, 0.04)).export(path)
    sim.set_objects([SceneObjectSpec('part', 'mesh', position=(0.0, 0.1, 0.02),
                                     mesh_path=str(path))])
    assert sim.model.body('part').mass[0] == pytest.approx(500.0 * 0.02 * 0.03 * 0.04)


@pytest.mark.parametrize('fields, message', [
    ({'shape': 'sphere'}, "unknown shape 'sphere'"),
    ({'shape': 'mesh', 'mesh_path': '/no/such.stl'}, 'is not a readable file'),
    ({'shape': 'box', 'size': (0.0, 0.1, 0.1)}, 'box size must be positive'),
    ({'shape': 'box', 'size': (0.1, 0.1, 0.1), 'mass': -1.0}, 'mass must be finite and >= 0'),
    ({'shape': 'box', 'size': (0.1, 0.1, 0.1), 'id': 'hand_base'}, 'is reserved'),
])
def test_bad_object_is_refused_and_the_scene_stays(sim, fields, message):
    sim.set_objects([cube()])
    with pytest.raises(ValueError, match=message):
        spec = dict({'id': 'thing', 'size': (0.1, 0.1, 0.1)}, **fields)
        sim.set_objects([SceneObjectSpec(**spec)])
    assert [obj.id for obj in sim.objects] == ['cube']
    sim.step_control_period()


def test_unreadable_mesh_file_is_refused(sim, tmp_path):
    path = tmp_path / 'broken.stl'
    path.write_text('not a mesh')
    with pytest.raises(ValueError, match='broken.stl'):
        sim.set_objects([SceneObjectSpec('part', 'mesh', mesh_path=str(path))])


def test_duplicate_ids_are_refused(sim):
    with pytest.raises(ValueError, match='object ids must be unique; repeated: cube'):
        sim.set_objects([cube(), cube((0.1, 0.0, None))])


def test_reset_restores_the_initial_state_and_is_deterministic(hand):
    sim = HandSimulator(hand, SimConfig(seed=2, tactile_noise_std=1.0),
                        STANDARD_SCENES['scene_cube'])
    initial_qpos = sim.data.qpos.copy()
    initial_tactile = sim.tactile()
    sim.set_base_target((0.0, 0.0, 0.05), (1, 0, 0, 0))
    for _ in range(30):
        sim.step_control_period(sim.motor_upper)
    time_before = sim.time
    sim.reset()
    np.testing.assert_array_equal(sim.data.qpos, initial_qpos)
    np.testing.assert_array_equal(sim.tactile(), initial_tactile)
    assert sim.time == pytest.approx(time_before)      # sim time never runs backward


def test_initial_posture_follows_the_initial_motors(hand):
    motors = np.array([m.lower for m in hand.motors]) + 0.2
    sim = HandSimulator(hand, SimConfig(initial_motor_positions=tuple(motors)))
    np.testing.assert_allclose(sim.joint_positions(), hand.free_motion_joints(motors))
    with pytest.raises(ValueError, match='initial_motor_positions must be 8 values'):
        HandSimulator(hand, SimConfig(initial_motor_positions=(0.0,) * 7))


def test_config_is_checked():
    with pytest.raises(ValueError, match='control_period .* must be a positive multiple'):
        SimConfig(control_period=0.0155)
    with pytest.raises(ValueError, match='position_error must be 3 half-widths'):
        SimConfig(position_error=(0.1, -0.1, 0.0))


def test_render_writes_a_png_or_says_why(sim, tmp_path):
    path = tmp_path / 'snapshot.png'
    try:
        sim.render(path, 320, 240)
    except RuntimeError as error:
        pytest.skip(f'no offscreen rendering here: {error}')
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.parametrize('arguments, message', [
    ({'camera': 'nowhere'}, "unknown camera 'nowhere'"),
    ({'width': 5000}, 'image size 5000 x 480 must be within'),
])
def test_render_refuses_bad_requests(sim, tmp_path, arguments, message):
    with pytest.raises(ValueError, match=message):
        sim.render(tmp_path / 'x.png', **arguments)


def test_divergence_resets_the_scene_and_keeps_time_monotonic(hand, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)      # MuJoCo's default warning handler writes MUJOCO_LOG.TXT
    sim = HandSimulator(hand, SimConfig(), STANDARD_SCENES['scene_cube'])
    initial_qpos = sim.data.qpos.copy()
    sim.step_control_period()
    before = sim.time
    sim.data.qvel[:] = np.nan
    sim.step_control_period()
    assert sim.diverged == 1
    assert sim.time >= before
    np.testing.assert_array_equal(sim.data.qpos, initial_qpos)


def test_step_period_returns_the_readings_of_the_period(hand):
    stepped = HandSimulator(hand, SimConfig(seed=3), [cube()])
    twin = HandSimulator(hand, SimConfig(seed=3), [cube()])
    targets = twin.motor_targets() + 0.2
    stepped.set_motor_targets(targets)
    readings = stepped.step_period()
    twin.step_control_period(targets)
    assert readings.time == pytest.approx(twin.time) and readings.time > 0.0
    np.testing.assert_array_equal(readings.joint_positions, twin.joint_positions())
    np.testing.assert_array_equal(readings.motor_positions, twin.motor_positions())
    np.testing.assert_array_equal(readings.motor_efforts, twin.motor_efforts())
    np.testing.assert_array_equal(readings.tactile, twin.tactile())
    np.testing.assert_array_equal(readings.base_pose[0], twin.base_pose()[0])
    assert readings.object_poses.keys() == twin.object_poses().keys()
