import math

import numpy as np
import pytest

from icub_hand_description import load_hand
from icub_grasp_controller.baseline import default_baseline_config
from icub_grasp_controller.pid import PidGains
from icub_grasp_controller.state_machine import (ContactReading, ControllerConfig, FingerReading,
                                                 GraspStateMachine, Phase, Strategy,
                                                 validate_goal)

HAND = load_hand()
DT = 0.02
OPPOSE = HAND.motor_index('r_thumb_oppose')
START = np.zeros(8)
START[OPPOSE] = 1.5


def config(**kw):
    values = dict(baseline=default_baseline_config(HAND),
                  force_pid=PidGains(kp=0.002, ki=0.05, kd=0.0, output_min=-0.3, output_max=1.0))
    values.update(kw)
    return ControllerConfig(**values)


def closing_trajectory(duration=1.0):
    """All motors, from START to proximal 1.2 rad and distal 2.0 rad over duration s."""
    end = START.copy()
    for finger in HAND.fingers.values():
        end[HAND.motor_index(finger.proximal_motor)] = 1.2
        end[HAND.motor_index(finger.distal_motor)] = 2.0
    return list(HAND.motor_names), [0.0, duration], [START.tolist(), end.tolist()]


class Plant:
    """Perfect position tracking; a finger touches once its proximal set-point passes
    contact_at (rad) and then presses with g_sa = touch_force + stiffness * (how far its
    proximal and distal set-points went on past their contact values), while that is > 0."""

    def __init__(self, contact_at, stiffness=100.0, touch_force=30.0):
        self.contact_at = dict(contact_at)
        self.stiffness = stiffness
        self.touch_force = touch_force
        self.flexion_at_contact = {}
        self.present = True
        self.stale = False

    def readings(self, set_points):
        fingers = {}
        for name, finger in HAND.fingers.items():
            flexion = np.array([set_points[HAND.motor_index(finger.proximal_motor)],
                                set_points[HAND.motor_index(finger.distal_motor)]])
            if self.present and flexion[0] >= self.contact_at.get(name, math.inf):
                self.flexion_at_contact.setdefault(name, flexion)
            force, hall = 0.0, 0.0
            if self.present and name in self.flexion_at_contact:
                pressed = float(np.sum(flexion - self.flexion_at_contact[name]))
                touch = self.touch_force.get(name) if isinstance(self.touch_force, dict) \
                    else self.touch_force
                force = float(np.clip(touch + self.stiffness * pressed, 0.0, 255.0))
            touching = force > 0.0
            if touching:
                hall = 0.2
            fingers[name] = FingerReading(in_contact=touching, tactile_force=force,
                                          hall_deviation=hall, source=1 if touching else 0)
        return fingers


def make_machine(**kw):
    transitions = []
    machine = GraspStateMachine(HAND, config(**kw), on_transition=transitions.append)
    machine.step(0.0, None, START)
    return machine, transitions


def run(machine, plant, t0, duration, stop=None):
    """Step every DT from t0 for duration s (or until stop(machine)); returns the end time."""
    t = t0
    while t < t0 + duration - 1e-9:
        t = round(t + DT, 9)
        set_points = machine.set_points
        contacts = None if plant is None else ContactReading(
            received=t, stale=plant.stale, fingers=plant.readings(set_points))
        machine.step(t, contacts, set_points)
        if stop and stop(machine):
            break
    return t


def start_planned(machine, t=0.0, **goal_kw):
    goal = validate_goal(HAND, machine.config, Strategy.PLANNED, *closing_trajectory(),
                         goal_kw.get('hardness', 0.0), goal_kw.get('touch_timeout', 0.0))
    machine.start(t, goal)


def held_grasp():
    """A planned grasp run to HOLD on the plain plant: machine, transitions, plant, time."""
    machine, transitions = make_machine()
    plant = Plant(CONTACTS)
    start_planned(machine)
    t = run(machine, plant, 0.0, 10.0, stop=lambda m: m.phase is Phase.HOLD)
    return machine, transitions, plant, t


def causes(transitions):
    return [(tr.source.name, tr.target.name, tr.cause) for tr in transitions]


CONTACTS = {'thumb': 0.6, 'index': 0.72, 'middle': 0.84}


def test_planned_goal_touches_grasps_and_holds():
    machine, transitions = make_machine()
    plant = Plant(CONTACTS)
    start_planned(machine)
    assert machine.phase is Phase.TOUCH and machine.goal_active
    t = run(machine, plant, 0.0, 5.0, stop=lambda m: m.phase is not Phase.TOUCH)
    assert machine.phase is Phase.GRASP
    # each finger froze at its own contact: the thumb stopped first, the middle last
    for name, angle in CONTACTS.items():
        proximal = machine.set_points[HAND.motor_index(HAND.fingers[name].proximal_motor)]
        assert angle <= proximal < angle + 1.2 * DT + 1e-9
    t = run(machine, plant, t, 5.0, stop=lambda m: m.phase is not Phase.GRASP)
    assert machine.phase is Phase.HOLD
    outcome = machine.take_outcome()
    assert outcome.success and outcome.final_phase is Phase.HOLD
    assert outcome.message.startswith('HOLD reached: touch_s=')
    assert outcome.touch_time == pytest.approx(0.84 / 1.2 + 0.1, abs=3 * DT)
    assert machine.take_outcome() is None
    assert not machine.goal_active
    # the force stays regulated in HOLD
    run(machine, plant, t, 1.0)
    assert machine.phase is Phase.HOLD
    forces = np.array(machine.forces())
    desired = np.array([machine._fingers[name].desired_force for name in HAND.finger_names])
    assert np.all(np.abs(forces - desired) < 10.0)
    kinds = [(s, g) for s, g, _ in causes(transitions) if s != g]
    assert kinds == [('IDLE', 'TOUCH'), ('TOUCH', 'GRASP'), ('GRASP', 'HOLD')]
    touched = [c for s, g, c in causes(transitions) if s == g == 'TOUCH']
    assert [c.split()[0] for c in touched] == ['thumb', 'index', 'middle']


def test_desired_force_is_eq_22_clamped():
    machine, transitions = make_machine(desired_force_min=20.0, desired_force_max=200.0)
    plant = Plant(CONTACTS, touch_force=40.0)
    start_planned(machine, hardness=0.5)
    run(machine, plant, 0.0, 5.0, stop=lambda m: m.phase is Phase.GRASP)
    # |omega_t| = |(1.2, 2.0)| rad/s over 1 s; g_d = 40 * 0.5 / |omega_t|, clamped to >= 20
    omega = math.hypot(1.2, 2.0)
    expected = max(40.0 * 0.5 / omega, 20.0)
    grasp = [c for s, g, c in causes(transitions) if g == 'GRASP' and s == 'TOUCH'][0]
    assert f'index g_d {expected:.1f}' in grasp


def test_every_finger_squeezes_at_the_largest_desired_force():
    machine, transitions = make_machine(desired_force_min=2.0, desired_force_max=200.0)
    plant = Plant(CONTACTS, touch_force={'thumb': 10.0, 'index': 40.0, 'middle': 20.0})
    start_planned(machine, hardness=0.5)
    run(machine, plant, 0.0, 5.0, stop=lambda m: m.phase is Phase.GRASP)
    # eq. (22) for the index, the hardest toucher, is the set-point of all three, the
    # thumb's thumb_force_ratio times it
    expected = 40.0 * 0.5 / math.hypot(1.2, 2.0)
    grasp = [c for s, g, c in causes(transitions) if g == 'GRASP' and s == 'TOUCH'][0]
    for name in HAND.finger_names:
        ratio = machine.config.thumb_force_ratio if name == 'thumb' else 1.0
        assert f'{name} g_d {expected * ratio:.1f}' in grasp


def test_touch_timeout_names_the_fingers_that_never_touched():
    machine, _ = make_machine()
    plant = Plant({'thumb': 0.6})
    start_planned(machine, touch_timeout=2.0)
    run(machine, plant, 0.0, 3.0)
    assert machine.phase is Phase.STOPPED
    outcome = machine.take_outcome()
    assert not outcome.success and outcome.final_phase is Phase.TOUCH
    assert outcome.message == 'touch time-out after 2 s: index, middle never touched'
    assert not machine.can_accept()[0]


def test_stale_flag_stops_the_fingers_and_aborts():
    machine, _ = make_machine()
    plant = Plant(CONTACTS)
    start_planned(machine)
    t = run(machine, plant, 0.0, 0.3)
    frozen = machine.set_points.copy()
    plant.stale = True
    run(machine, plant, t, DT)
    assert machine.phase is Phase.STOPPED
    assert machine.take_outcome().message == \
        'sensor stream stale: /hand/contacts reports stale inputs'
    run(machine, plant, t + DT, 0.5)
    assert np.array_equal(machine.set_points, frozen)


def test_missing_contacts_abort_after_the_timeout():
    machine, _ = make_machine(contacts_timeout=0.1)
    plant = Plant(CONTACTS)
    start_planned(machine)
    t = run(machine, plant, 0.0, 0.2)
    t_stop = run(machine, None, t, 1.0, stop=lambda m: m.phase is Phase.STOPPED)
    assert t_stop - t <= 0.12 + 1e-9
    assert machine.take_outcome().message.startswith(
        'sensor stream stale: no /hand/contacts for 0.1')


def test_no_contacts_at_all_abort():
    machine, _ = make_machine(contacts_timeout=0.1)
    start_planned(machine)
    run(machine, None, 0.0, 0.5)
    assert machine.take_outcome().message == 'sensor stream stale: no /hand/contacts for 0.1 s'


def test_object_lost_during_hold_is_reported_in_the_status():
    machine, _, plant, t = held_grasp()
    assert machine.take_outcome().success
    plant.present = False
    run(machine, plant, t, 1.0)
    assert machine.phase is Phase.STOPPED
    assert machine.status == 'STOPPED: object lost: no finger in contact for 0.3 s during HOLD'
    assert machine.take_outcome() is None


def test_contact_gone_during_grasp_is_not_object_lost_but_times_out():
    # contacts flicker off while the force builds up: only HOLD checks for a lost object
    machine, _ = make_machine(force_settle_time=5.0, grasp_timeout=1.0)
    plant = Plant(CONTACTS)
    start_planned(machine)
    t = run(machine, plant, 0.0, 10.0, stop=lambda m: m.phase is Phase.GRASP)
    plant.present = False
    run(machine, plant, t, 2.0)
    outcome = machine.take_outcome()
    assert outcome.final_phase is Phase.GRASP
    assert outcome.message.startswith('grasp time-out: forces not settled within 1 s')


def test_force_above_lost_force_keeps_holding_without_in_contact():
    machine, _, plant, t = held_grasp()
    for _ in range(50):   # in_contact off, force on: still held
        t = round(t + DT, 9)
        fingers = {n: FingerReading(False, r.tactile_force, 0.0)
                   for n, r in plant.readings(machine.set_points).items()}
        machine.step(t, ContactReading(t, False, fingers), machine.set_points)
    assert machine.phase is Phase.HOLD


class OpposingThumbPlant(Plant):
    """Once touched, the thumb opposes index and middle together: the object pressed on
    it, it reads the sum of their forces, whether it presses on itself or backs off."""

    def readings(self, set_points):
        fingers = super().readings(set_points)
        if 'thumb' in self.flexion_at_contact:
            carried = fingers['index'].tactile_force + fingers['middle'].tactile_force
            fingers['thumb'] = FingerReading(carried > 0.0, carried, 0.2, 1)
        return fingers


def grasp_against_an_opposing_thumb(thumb_force_ratio):
    """Grasp an OpposingThumbPlant until HOLD (asserted); the machine and its transitions."""
    machine, transitions = make_machine(grasp_timeout=2.0, thumb_force_ratio=thumb_force_ratio)
    start_planned(machine)
    run(machine, OpposingThumbPlant(CONTACTS), 0.0, 10.0,
        stop=lambda m: m.phase in (Phase.HOLD, Phase.STOPPED))
    assert machine.phase is Phase.HOLD, causes(transitions)
    return machine, transitions


def test_a_thumb_carrying_both_fingers_above_its_g_d_settles():
    machine, _ = grasp_against_an_opposing_thumb(thumb_force_ratio=1.0)
    forces = machine.filtered_forces()
    assert forces['thumb'] > machine.config.desired_force_max


def test_a_thumb_at_twice_the_fingers_g_d_lets_both_reach_theirs():
    machine, transitions = grasp_against_an_opposing_thumb(thumb_force_ratio=2.0)
    hold = [c for s, g, c in causes(transitions) if g == 'HOLD'][0]
    assert 'at its limit' not in hold
    forces = machine.filtered_forces()
    tolerance = machine.config.force_tolerance
    for name in ('index', 'middle'):
        assert forces[name] >= machine._fingers[name].desired_force - tolerance
    assert forces['thumb'] == pytest.approx(forces['index'] + forces['middle'])


def test_grasp_timeout_when_the_force_never_settles():
    machine, _ = make_machine(grasp_timeout=1.0, desired_force_min=20.0)
    plant = Plant(CONTACTS, stiffness=0.0, touch_force=5.0)   # force stuck far below g_d
    start_planned(machine)
    run(machine, plant, 0.0, 10.0, stop=lambda m: m.phase is Phase.STOPPED)
    outcome = machine.take_outcome()
    assert outcome.message.startswith('grasp time-out: forces not settled within 1 s')
    # the PID output saturated at output_max: the distal motor stopped there
    distal = HAND.motor_index('r_index_distal')
    contact = machine.set_points[distal]
    assert contact <= HAND.motor(HAND.motor_names[distal]).upper


@pytest.mark.parametrize('thumb_force, holds', [(45.0, True), (35.0, False)])
def test_grasp_timeout_holds_when_every_finger_presses_at_its_least_g_d(thumb_force, holds):
    # g_d 60 (thumb 120) and a slow PID far from its limit: never settled. The least g_d is
    # desired_force_min 20, the thumb's 40.
    gains = PidGains(kp=0.0, ki=0.01, kd=0.0, output_min=-0.3, output_max=1.0)
    machine, transitions = make_machine(grasp_timeout=1.0, desired_force_min=20.0,
                                        force_pid=gains)
    plant = Plant(CONTACTS, stiffness=0.0,
                  touch_force={'thumb': thumb_force, 'index': 30.0, 'middle': 30.0})
    start_planned(machine, hardness=10.0)
    run(machine, plant, 0.0, 10.0, stop=lambda m: m.phase in (Phase.HOLD, Phase.STOPPED))
    outcome = machine.take_outcome()
    assert outcome.grasp_time == pytest.approx(1.0, abs=2 * DT)
    if holds:
        assert machine.phase is Phase.HOLD and outcome.success
        hold = [c for s, g, c in causes(transitions) if g == 'HOLD'][0]
        assert hold.startswith('grasp time-out after 1 s with every finger in contact'), hold
    else:
        assert machine.phase is Phase.STOPPED and not outcome.success
        assert outcome.message.startswith('grasp time-out: forces not settled within 1 s')


def test_open_removes_forces_then_returns_to_the_posture():
    machine, transitions, plant, t = held_grasp()
    machine.take_outcome()
    accepted, reason = machine.can_accept()
    assert not accepted and reason == 'the hand is not open (phase HOLD); call ~/open first'
    held = machine.set_points.copy()
    assert machine.request_open(t) == 'opening'
    assert machine.phase is Phase.OPEN
    flexion = [HAND.motor_index(m) for f in HAND.fingers.values()
               for m in (f.proximal_motor, f.distal_motor)]
    oppose = [OPPOSE]
    t = run(machine, plant, t, 10.0, stop=lambda m: any(
        c.startswith('forces removed') for _, _, c in causes(transitions)))
    # forces first: the flexion motors went back to their contact posture, the thumb's
    # opposition did not move yet
    assert np.array_equal(machine.set_points[oppose], held[oppose])
    at_contact = np.concatenate([plant.flexion_at_contact[name] for name in HAND.finger_names])
    assert np.allclose(machine.set_points[flexion], at_contact)
    run(machine, plant, t, 10.0, stop=lambda m: m.is_open)
    assert machine.phase is Phase.IDLE and machine.is_open
    expected = np.array([m.lower for m in HAND.motors])
    expected[OPPOSE] = START[OPPOSE]     # the thumb stays opposed
    assert np.allclose(machine.set_points, expected)
    assert machine.can_accept() == (True, '')
    assert machine.request_open(t) == 'already open'


def test_open_during_touch_ends_the_goal():
    machine, _ = make_machine()
    start_planned(machine)
    run(machine, Plant(CONTACTS), 0.0, 0.2)
    machine.request_open(0.2)
    outcome = machine.take_outcome()
    assert not outcome.success and outcome.message == 'opened by ~/open during TOUCH'


def test_new_goal_rejected_while_active_and_before_motor_states():
    machine, _ = make_machine()
    start_planned(machine)
    with pytest.raises(ValueError, match=r'a goal is active \(phase TOUCH\)'):
        start_planned(machine)
    fresh = GraspStateMachine(HAND, config())
    assert fresh.can_accept() == (False, 'no /hand/motor_states received yet')


def test_cancel_stops_the_fingers():
    machine, _ = make_machine()
    start_planned(machine)
    t = run(machine, Plant(CONTACTS), 0.0, 0.3)
    machine.cancel(t)
    frozen = machine.set_points.copy()
    run(machine, Plant(CONTACTS), t, 0.5)
    assert machine.phase is Phase.STOPPED and not machine.goal_active
    assert np.array_equal(machine.set_points, frozen)
    assert machine.take_outcome() is None


def test_approach_moves_to_the_first_point_at_bounded_speed():
    machine, _ = make_machine(approach_speed=1.0)
    names, times, points = closing_trajectory()
    points[0][OPPOSE] = 0.5   # 1.0 rad from START: a 1 s approach first
    goal = validate_goal(HAND, machine.config, Strategy.PLANNED, names, times, points, 0, 0)
    machine.start(0.0, goal)
    run(machine, Plant({}), 0.0, 0.5)
    assert machine.set_points[OPPOSE] == pytest.approx(1.0)
    run(machine, Plant({}), 0.5, 0.5)
    assert machine.set_points[OPPOSE] == pytest.approx(0.5)


def test_time_jump_back_aborts():
    machine, _ = make_machine()
    start_planned(machine, t=5.0)
    machine.step(5.02, ContactReading(5.02, False, {}), START)
    machine.step(0.0, ContactReading(0.0, False, {}), START)
    assert machine.take_outcome().message == 'time jumped back to 0.000 s (simulator reset?)'


@pytest.mark.parametrize('strategy, names, times, positions, hardness, timeout, text', [
    (0, [], [], [], 0.0, 0.0,
     'trajectory.points is empty (PLANNED needs the planned trajectory)'),
    (7, [], [], [], 0.0, 0.0, 'strategy 7 is not PLANNED (0) or BASELINE (1)'),
    (0, ['r_index_distal'], [0.0], [[0.1]], -1.0, 0.0,
     'hardness must be finite and >= 0 (0 = default), got -1.0'),
    (1, [], [], [], 0.0, math.nan,
     'touch_timeout must be finite and >= 0 (0 = default), got nan'),
    (0, ['r_pinky'], [0.0], [[0.1]], 0.0, 0.0, "trajectory.joint_names: unknown motor 'r_pinky'"),
    (1, ['r_index_distal'], [0.0], [[math.inf]], 0.0, 0.0,
     'trajectory.points[0].positions: r_index_distal is inf'),
])
def test_invalid_goals_name_the_field(strategy, names, times, positions, hardness, timeout,
                                      text):
    with pytest.raises(ValueError) as error:
        validate_goal(HAND, config(), strategy, names, times, positions, hardness, timeout)
    assert str(error.value).startswith(text)


def test_goal_defaults():
    goal = validate_goal(HAND, config(), 1, [], [], [], 0.0, 0.0)
    assert (goal.strategy, goal.trajectory, goal.hardness, goal.touch_timeout) == \
        (Strategy.BASELINE, None, 2.0, 5.0)


def start_baseline(machine, t=0.0):
    machine.start(t, validate_goal(HAND, machine.config, Strategy.BASELINE, [], [], [], 0, 0))


def test_baseline_closes_until_each_finger_exceeds_its_threshold_then_holds():
    machine, transitions = make_machine()
    plant = Plant({'thumb': 0.6, 'index': 1.0, 'middle': 0.9})
    start_baseline(machine)
    t = run(machine, plant, 0.0, 20.0, stop=lambda m: m.phase is not Phase.TOUCH)
    assert machine.phase is Phase.HOLD
    outcome = machine.take_outcome()
    assert outcome.success and outcome.message.startswith('HOLD reached')
    events = [c for s, g, c in causes(transitions) if s == g == 'TOUCH']
    stops = [e.split()[0] for e in events if e.endswith('> 0.1)')]
    assert sorted(stops) == ['index', 'middle', 'thumb']
    assert 'waypoint 0 reached' in events
    held = machine.set_points.copy()
    run(machine, plant, t, 1.0)
    assert np.array_equal(machine.set_points, held)       # no force control: positions held


def test_baseline_stops_a_finger_within_the_motor_ranges():
    # MuJoCo's joint limits are soft: a finger stopped on contact takes its measured
    # positions as set-points, which must not command a motor past its range.
    machine, _ = make_machine()
    start_baseline(machine)
    lower = np.array([m.lower for m in HAND.motors])
    upper = np.array([m.upper for m in HAND.motors])
    measured = START.copy()
    measured[OPPOSE] = upper[OPPOSE] + 1e-3
    spread = HAND.motor_index('r_hand_finger')
    measured[spread] = lower[spread] - 1e-3
    touching = {name: FingerReading(in_contact=True, tactile_force=200.0, hall_deviation=1.0,
                                    source=3) for name in HAND.finger_names}
    machine.step(DT, ContactReading(received=DT, stale=False, fingers=touching), measured)
    assert machine.phase is Phase.HOLD
    assert np.all(machine.set_points >= lower) and np.all(machine.set_points <= upper)
    assert machine.set_points[OPPOSE] == upper[OPPOSE]


def test_baseline_fails_when_a_finger_never_touches():
    machine, transitions = make_machine()
    start_baseline(machine)
    run(machine, Plant({'thumb': 0.6, 'index': 1.0}), 0.0, 30.0,
        stop=lambda m: m.phase is not Phase.TOUCH)
    assert machine.take_outcome().message == \
        'baseline: close_hand ended without contact of middle'


def test_baseline_waypoint_timeout_moves_on():
    machine, transitions = make_machine()
    start_baseline(machine)
    plant = Plant({})
    # measured positions lag: the waypoint is never "reached", so each one times out
    t = 0.0
    while machine.phase is Phase.TOUCH and t < 20.0:
        t = round(t + DT, 9)
        machine.step(t, ContactReading(t, False, plant.readings(machine.set_points)), START)
    events = [c for s, g, c in causes(transitions) if s == g == 'TOUCH']
    assert events[0] == 'waypoint 0 timed out after 2.00 s'
    assert machine.phase is Phase.STOPPED


@pytest.mark.parametrize('kw, text', [
    (dict(force_tolerance=0.0), 'force_tolerance must be finite and > 0, got 0.0'),
    (dict(desired_force_min=200.0), 'desired_force_min 200.0 must be in'),
    (dict(open_posture=(0.0,) * 3), 'open_posture needs 8 values'),
    (dict(open_posture=(9.0,) * 8), 'open_posture: r_hand_finger = 9.0 rad outside'),
])
def test_bad_config_raises(kw, text):
    with pytest.raises(ValueError) as error:
        GraspStateMachine(HAND, config(**kw))
    assert str(error.value).startswith(text)


class FlickeringPlant(Plant):
    """Every other sample of g_sa reads 1, as the simulated pads do."""

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self.samples = 0

    def readings(self, set_points):
        fingers = super().readings(set_points)
        self.samples += 1
        if self.samples % 2:
            fingers = {name: FingerReading(r.in_contact, min(r.tactile_force, 1.0),
                                           r.hall_deviation, r.source)
                       for name, r in fingers.items()}
        return fingers


def test_force_feedback_is_the_windowed_maximum():
    machine, _ = make_machine(force_window=0.1)
    plant = FlickeringPlant(CONTACTS)
    start_planned(machine)
    run(machine, plant, 0.0, 10.0, stop=lambda m: m.phase in (Phase.HOLD, Phase.STOPPED))
    assert machine.phase is Phase.HOLD
    assert all(force > 10.0 for force in machine.forces())
