"""asr_headless refuses a bad policy parameter at start-up, in one sentence, before a bag exists."""

from __future__ import annotations

from pathlib import Path

import pytest

from asr_experiments.headless_cli import main


@pytest.mark.parametrize(('bad', 'sentence'), [
    ('path_term:=metres', "Unknown path term 'metres'; choose one of sum, rate."),
    ('policy:=greedy', "Unknown policy 'greedy'; choose one of"),
    ('epsilon:=3.0', 'The exploration noise must lie in [0, 1], not 3.0.'),
])
def test_a_bad_policy_parameter_stops_the_headless_runner_with_one_sentence(bad: str, sentence: str, tmp_path: Path,
                                                                            capsys) -> None:
    assert main(['--param', f'policy:{bad}', '--budget', '2', '--output', str(tmp_path / 'bag')]) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1 and sentence in error, error
    assert not (tmp_path / 'bag').exists()
