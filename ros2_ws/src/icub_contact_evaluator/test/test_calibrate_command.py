import pathlib

import numpy as np
import pytest
import yaml

from icub_contact_evaluator.calibration import Recording
from icub_contact_evaluator.contact_evaluator_node import calibrate_main
from icub_contact_evaluator.parameters import ContactEvaluatorParameters
from icub_hand_description.schema import from_values, specs
from icub_hand_description import load_hand

CONFIG = pathlib.Path(__file__).parent.parent / 'config' / 'contact_evaluator.yaml'


def quiet_recording(path):
    hand = load_hand()
    rng = np.random.default_rng(9)
    samples = 300
    Recording(finger_names=hand.finger_names, stamps_ns=np.arange(samples) * 20_000_000,
              taxels=rng.integers(0, 3, (samples, 3, 12)),
              distal_joints=rng.normal(0.5, 0.01, (samples, 3, 2)),
              distal_motors=np.ones((samples, 3))).save(path)


def test_calibrate_command_writes_a_parameter_file(tmp_path, capsys):
    quiet_recording(tmp_path / 'quiet.npz')
    output = tmp_path / 'calibrated.yaml'
    calibrate_main(['calibrate_contacts', '--recording', str(tmp_path / 'quiet.npz'),
                    '--config', str(CONFIG), '-o', str(output), '--factor', '3'])
    assert f'wrote {output} from 300 samples' in capsys.readouterr().out
    text = output.read_text()
    assert '# threshold = 3.0 * max(95th percentile, floor) + margin' in text
    parameters = yaml.safe_load(text)['contact_evaluator']['ros__parameters']
    assert parameters['tactile_force_thresholds'] == [8.0, 8.0, 8.0]     # 3 * 2 + 2


@pytest.mark.parametrize('arguments, message', [
    (['--recording', '/nonexistent.npz'], 'No such file or directory'),
    (['--recording', 'REC', '--percentile', '0'], 'percentile must lie in (0, 100], got 0.0'),
])
def test_calibrate_command_reports_errors(tmp_path, capsys, arguments, message):
    quiet_recording(tmp_path / 'quiet.npz')
    arguments = [str(tmp_path / 'quiet.npz') if a == 'REC' else a for a in arguments]
    with pytest.raises(SystemExit) as exit_info:
        calibrate_main(['calibrate_contacts', '--config', str(CONFIG),
                        '-o', str(tmp_path / 'out.yaml')] + arguments)
    assert exit_info.value.code == 1
    assert message in capsys.readouterr().err
    assert not (tmp_path / 'out.yaml').exists()


def test_node_parameters_are_validated():
    parameters = from_values(ContactEvaluatorParameters, {})
    assert parameters.stale_timeout == 0.2
    assert parameters.contact_config(3).cutoff_frequency_hz == 4.0
    with pytest.raises(ValueError) as error:
        from_values(ContactEvaluatorParameters, {'stale_timeout': 0.0})
    assert str(error.value) == 'stale_timeout must be positive and finite, got 0.0'
    short = {name: [1.0, 1.0] for name in specs(ContactEvaluatorParameters)
             if name.endswith('_thresholds')}
    with pytest.raises(ValueError) as error:
        from_values(ContactEvaluatorParameters, short).contact_config(3)
    assert str(error.value) == ('force_disturbance_thresholds must have one value per finger '
                                '(3), got 2')


def test_shipped_config_matches_the_declared_defaults():
    shipped = yaml.safe_load(CONFIG.read_text())['contact_evaluator']['ros__parameters']
    assert shipped == {name: spec.default
                       for name, spec in specs(ContactEvaluatorParameters).items()}
