"""The shipped step's rule: the shortest mean path among the steps near the best mean completeness."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from asr_common.errors import ConfigError
from asr_experiments.evaluation import EpisodeRow
from asr_experiments.selection import choose, selection_record


def row(*, scene_seed: int, path: float, completeness: float, complete: bool = False) -> EpisodeRow:
    return EpisodeRow(method='learned', scene='two_room', scene_seed=scene_seed, run_seed=0, frames=200,
                      complete=complete, path_length=path, episode_return=-path, psnr=20.0, ssim=0.5, lpips=None,
                      depth_mae=0.05, coverage=completeness, completeness=completeness, decision_time=0.1,
                      wall_seconds=60.0)


def episodes(path: float, completeness: float) -> list[EpisodeRow]:
    """Two validation episodes around the given means."""
    return [row(scene_seed=1000000, path=path - 1, completeness=completeness - 0.01, complete=True),
            row(scene_seed=1000001, path=path + 1, completeness=completeness + 0.01)]


def test_the_shortest_path_near_the_best_completeness_wins() -> None:
    selection = choose({500: episodes(30.0, 0.80), 1000: episodes(25.0, 0.79), 1500: episodes(10.0, 0.70)})
    assert selection.step == 1000  # 1500 is shorter but maps less; 500 maps as much along a longer path
    assert [r.step for r in selection.results] == [500, 1000, 1500]
    assert selection.results[1].path_length.mean == pytest.approx(25.0)
    assert selection.results[0].complete == 1 and selection.results[0].episodes == 2
    assert selection.episodes == ('two_room:1000000:0', 'two_room:1000001:0')
    assert selection.why.startswith('step 1000: the shortest mean path (25.00 m) of the 2 of 3 steps')


def test_a_tie_goes_to_the_earliest_step_and_no_tolerance_takes_the_most_complete() -> None:
    assert choose({1000: episodes(20.0, 0.8), 500: episodes(20.0, 0.8)}).step == 500
    assert choose({500: episodes(30.0, 0.80), 1000: episodes(25.0, 0.79)}, tolerance=0.0).step == 500


def test_steps_must_run_the_same_episodes() -> None:
    other = [row(scene_seed=1000002, path=20.0, completeness=0.8), row(scene_seed=1000001, path=20.0,
                                                                       completeness=0.8)]
    with pytest.raises(ConfigError, match='ran different validation episodes'):
        choose({500: episodes(30.0, 0.8), 1000: other})
    with pytest.raises(ConfigError, match='no step to choose'):
        choose({})
    with pytest.raises(ConfigError, match='at least 0'):
        choose({500: episodes(30.0, 0.8)}, tolerance=-0.1)


def test_the_record_is_what_a_model_file_can_hold(tmp_path: Path) -> None:
    record = selection_record(choose({500: episodes(30.0, 0.80), 1000: [row(scene_seed=1000000, path=5.0,
                                                                            completeness=0.9),
                                                                        row(scene_seed=1000001, path=5.0,
                                                                            completeness=0.9)]}))
    torch.save({'selection': record}, tmp_path / 'file.pt')
    read = torch.load(tmp_path / 'file.pt', weights_only=True)['selection']
    assert read == record and read['step'] == 1000
    assert [r['step'] for r in read['results']] == [500, 1000]


def test_an_interrupted_selection_says_how_to_go_on(tmp_path, monkeypatch, capsys) -> None:
    from asr_experiments import evaluate_cli, select_cli  # noqa: PLC0415 - the command whose evaluation is stopped

    def interrupted(args) -> None:
        raise KeyboardInterrupt(f'interrupted; the same command with --resume --output {args.output} runs the rest.')

    (tmp_path / 'train').mkdir()
    (tmp_path / 'train' / 'checkpoint_100.pt').touch()
    monkeypatch.setattr(evaluate_cli, 'evaluate', interrupted)  # a Ctrl-C during step 100's episodes
    code = select_cli.main([str(tmp_path / 'train'), '--output', str(tmp_path / 'select')])
    message = capsys.readouterr().err.strip()
    assert code == 130
    assert message == (f'asr_select: interrupted at step 100; the same command with --resume runs the rest of the '
                       f'selection in {tmp_path / "select"}.')
