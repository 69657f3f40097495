"""Messages to numpy and back; every check of an incoming message's contents lives here."""

import numpy as np

from icub_contact_evaluator.contact import ContactEstimate
from icub_grasp_interfaces.msg import ContactState, FingerContact


def stamp_to_ns(stamp) -> int:
    """A builtin_interfaces/Time as integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def taxels_from_msg(msg, finger_names: tuple[str, ...], taxels_per_finger: int) -> np.ndarray:
    """Taxel rows (F, T), 8-bit, of a TactileArray, reordered to finger_names.

    ValueError names what is wrong: an unknown, repeated or missing finger, a taxel
    count other than taxels_per_finger, or a values array of the wrong length.
    """
    names = list(msg.finger_names)
    unknown = [name for name in names if name not in finger_names]
    if unknown:
        raise ValueError(f'TactileArray.finger_names: unknown finger(s) {unknown}; '
                         f'known: {list(finger_names)}')
    if len(set(names)) != len(names):
        raise ValueError(f'TactileArray.finger_names: repeated finger in {names}')
    missing = [name for name in finger_names if name not in names]
    if missing:
        raise ValueError(f'TactileArray.finger_names: missing finger(s) {missing}')
    if msg.taxels_per_finger != taxels_per_finger:
        raise ValueError(f'TactileArray.taxels_per_finger: expected {taxels_per_finger}, '
                         f'got {msg.taxels_per_finger}')
    values = np.frombuffer(bytes(msg.values), dtype=np.uint8)
    if values.size != len(names) * taxels_per_finger:
        raise ValueError(f'TactileArray.values: expected {len(names) * taxels_per_finger} '
                         f'values ({len(names)} fingers x {taxels_per_finger}), '
                         f'got {values.size}')
    rows = values.reshape(len(names), taxels_per_finger)
    return rows[[names.index(name) for name in finger_names]].astype(float)


def positions_by_name(msg, wanted: tuple[str, ...], topic: str) -> np.ndarray:
    """Positions (len(wanted),) of the named joints in a sensor_msgs/JointState.

    Other joints in the message are ignored. ValueError names the topic and the
    problem: name and position of different lengths, a wanted joint missing or
    repeated, or a non-finite position.
    """
    names = list(msg.name)
    if len(msg.position) != len(names):
        raise ValueError(f'{topic}: {len(names)} names but {len(msg.position)} positions')
    missing = [name for name in wanted if name not in names]
    if missing:
        raise ValueError(f'{topic}: missing {missing}')
    repeated = [name for name in wanted if names.count(name) > 1]
    if repeated:
        raise ValueError(f'{topic}: repeated {repeated}')
    positions = np.array([msg.position[names.index(name)] for name in wanted], dtype=float)
    if not np.all(np.isfinite(positions)):
        bad = [name for name, value in zip(wanted, positions) if not np.isfinite(value)]
        raise ValueError(f'{topic}: non-finite position of {bad}')
    return positions


def contact_state_msg(header, finger_names: tuple[str, ...], estimate: ContactEstimate,
                      stale: bool) -> ContactState:
    """A ContactState with one FingerContact per finger, in finger_names order."""
    fingers = [FingerContact(finger=name, in_contact=bool(estimate.in_contact[i]),
                             source=int(estimate.source[i]),
                             tactile_force=float(estimate.tactile_force[i]),
                             force_disturbance=float(estimate.force_disturbance[i]),
                             hall_deviation=float(estimate.hall_deviation[i]))
               for i, name in enumerate(finger_names)]
    return ContactState(header=header, stale=bool(stale), fingers=fingers)
