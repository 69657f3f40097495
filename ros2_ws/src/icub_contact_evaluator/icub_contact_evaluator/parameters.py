"""contact_evaluator_node's parameters: the one place of their defaults, units and bounds.

The detector settings take their defaults from ``ContactConfig``, which checks them;
the thresholds are per finger in the hand description's finger order. Every
parameter can be set live (the evaluator restarts with the new values).
"""

from dataclasses import dataclass

from icub_hand_description.schema import check_fields, parameter, shared_fields

from icub_contact_evaluator.contact import ContactConfig

_POSITIVE = 'positive and finite'


@dataclass(frozen=True)
class ContactEvaluatorParameters:
    """Every parameter of contact_evaluator_node; ValueError naming the first bad one."""

    force_disturbance_thresholds: tuple[float, ...] = parameter(
        (5.0, 5.0, 5.0), 'h_fa per finger: contact when g_fa exceeds it, eq. (21)',
        unit='8-bit units', gt=0.0, rule=_POSITIVE)
    tactile_force_thresholds: tuple[float, ...] = parameter(
        (8.0, 8.0, 8.0), 'h_sa per finger: contact while g_sa exceeds it (steady pressure; '
        'an addition to eq. (21))', unit='8-bit units', gt=0.0, rule=_POSITIVE)
    hall_deviation_thresholds: tuple[float, ...] = parameter(
        (0.1, 0.1, 0.1), 'h_sp per finger: contact when g_sp exceeds it, eq. (21)',
        unit='rad', gt=0.0, rule=_POSITIVE)
    release_fraction: float = parameter(
        ContactConfig.release_fraction, 'a detector releases when its signals fall below this '
        'fraction of the thresholds', gt=0.0, le=1.0, rule='in (0, 1]')
    debounce_samples: int = parameter(
        ContactConfig.debounce_samples, 'consecutive samples above a threshold to switch '
        'contact on', ge=1)
    release_samples: int = parameter(
        ContactConfig.release_samples, 'consecutive samples below the release level to switch '
        'contact off', ge=1)
    cutoff_frequency_hz: float = parameter(
        ContactConfig.cutoff_frequency_hz, 'cut-off of the high-pass filter of eq. (19)',
        unit='Hz', gt=0.0)
    sample_rate_hz: float = parameter(
        ContactConfig.sample_rate_hz, 'nominal tactile sample rate', unit='Hz', gt=0.0)
    interval_tolerance: float = parameter(
        ContactConfig.interval_tolerance, 'fraction of the nominal period treated as jitter; '
        'other intervals redesign the filter', ge=0.0)
    max_sample_interval: float = parameter(
        ContactConfig.max_sample_interval, 'longest tactile interval filtered; a longer gap '
        'resets the filter', unit='s', gt=0.0)
    stale_timeout: float = parameter(
        0.2, 'joint or motor states older than this before a tactile sample, or no tactile '
        'sample for this long (node clock), mark the contact state stale', unit='s', gt=0.0,
        rule=_POSITIVE)

    def __post_init__(self):
        """Check every bound, then the evaluator's config (its filter design)."""
        check_fields(self)
        self.contact_config()

    def contact_config(self, finger_count: int | None = None) -> ContactConfig:
        """The evaluator's config; ValueError unless the thresholds are per finger."""
        config = ContactConfig(**shared_fields(self, ContactConfig))
        if finger_count is not None and config.finger_count != finger_count:
            raise ValueError(f'force_disturbance_thresholds must have one value per finger '
                             f'({finger_count}), got {config.finger_count}')
        return config
