"""Issue 23: ``simulate`` exits 1 when the run does not reach its goal, as ``mission`` does."""

import json

from auv_smc_ros.commands import main
import pytest


def test_simulate_exits_1_with_one_line_when_the_run_is_not_reached(tmp_path, capfd):
    out, csv = tmp_path / 'run.json', tmp_path / 'run.csv'
    assert main(['simulate', '--scenario', 'ros_dp', '--duration', '2', '--json', str(out),
                 '--trajectory', str(csv)]) == 1
    captured = capfd.readouterr()
    errors = [line for line in captured.err.splitlines() if 'error' in line]
    assert len(errors) == 1 and errors[0].startswith(
        'simulate: error: scenario ros_dp NOT reached: not within its 2 s (final distance '), \
        captured.err
    assert 'ros_dp: NOT reached' in captured.out
    assert json.loads(out.read_text())['reached'] is False     # the outputs are written
    assert csv.read_text().count('\n') > 10


def test_simulate_exits_0_when_the_run_is_reached(capfd):
    assert main(['simulate', '--scenario', 'ros_dp']) == 0
    captured = capfd.readouterr()
    assert 'ros_dp: REACHED' in captured.out and 'error' not in captured.err


def test_simulate_help_documents_the_exit_status(capsys):
    with pytest.raises(SystemExit):
        main(['simulate', '--help'])
    assert '1 it did not' in ' '.join(capsys.readouterr().out.split())
