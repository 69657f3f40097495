"""The model folder: files equal the generator's output; every scene loads and steps cleanly."""

import pathlib

import mujoco
import numpy as np
import pytest

from icub_hand_sim.mjcf import model_files, PAD_SENSOR_QUANTITIES, PAD_SLOTS_WIDTH, pad_sensor
from icub_hand_sim.scene import STANDARD_SCENES
from icub_hand_sim.simulator import HandSimulator, SimConfig

MODEL_FOLDER = pathlib.Path(__file__).resolve().parents[1] / 'model'


def test_committed_files_equal_the_generated_ones(hand):
    for name, text in model_files(hand).items():
        assert (MODEL_FOLDER / name).read_text() == text, (
            f'model/{name} is stale: run python -m icub_hand_sim.mjcf')


@pytest.mark.parametrize('scene', sorted(STANDARD_SCENES))
def test_scene_file_loads(scene):
    model = mujoco.MjModel.from_xml_path(str(MODEL_FOLDER / f'{scene}.xml'))
    assert model.nu == 8
    assert sum(model.site(i).name.split('_')[1] == 'taxel' for i in range(model.nsite)) == 36


@pytest.mark.parametrize('scene', sorted(STANDARD_SCENES))
def test_scene_steps_with_random_commands_without_warning(hand, scene):
    sim = HandSimulator(hand, SimConfig(seed=3), STANDARD_SCENES[scene])
    rng = np.random.default_rng(7)
    lower, upper = sim.motor_lower, sim.motor_upper
    for period in range(150):                   # 3 s of sim time
        if period % 10 == 0:
            sim.set_motor_targets(rng.uniform(lower, upper))
        if period == 50:
            sim.set_base_target((0.01, -0.01, 0.12), (1.0, 0.0, 0.0, 0.0))
        sim.step_control_period()
    assert sim.warnings() == {}
    assert np.all(np.isfinite(sim.data.qpos))
    assert sim.time == pytest.approx(3.0)
    for object_id, (position, _) in sim.object_poses().items():
        assert position[2] > 0.0, f'{object_id} fell through the table'


def test_actuators_are_in_motor_order(hand):
    model = HandSimulator(hand).model
    assert tuple(model.actuator(i).name for i in range(model.nu)) == hand.motor_names


def test_hand_does_not_collide_with_itself(hand):
    sim = HandSimulator(hand)
    sim.set_motor_targets(sim.motor_upper)
    for _ in range(100):
        sim.step_control_period()
    hand_bodies = set(range(1, sim.model.nbody))
    contacts = [sim.data.contact[i] for i in range(sim.data.ncon)]
    assert all(sim.model.geom_bodyid[c.geom1] not in hand_bodies
               or sim.model.geom_bodyid[c.geom2] not in hand_bodies for c in contacts)


def test_the_pads_sensors_are_the_models_only_ones_finger_after_finger(hand):
    """HandSimulator reads each physics step's sensordata as one block per pad."""
    sim = HandSimulator(hand, SimConfig(), STANDARD_SCENES['scene_hanoi'])
    names = [sim.model.sensor(i).name for i in range(sim.model.nsensor)]
    assert names == [pad_sensor(finger, quantity) for finger in hand.finger_names
                     for quantity in PAD_SENSOR_QUANTITIES]
    assert sim.model.sensor(pad_sensor(hand.finger_names[0], 'contacts')).dim[0] == \
        PAD_SLOTS_WIDTH
