"""Table I's test scenes stay held out: the suite and every process it starts refuse them, no test, benchmark
or script names one, and no shipped model learnt from one."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from asr_common.errors import SceneError
from asr_policy.learned.model_file import read_checkpoint
from asr_policy.learned.shipped import shipped_checkpoints
from asr_sim_bridge.sim.builtin_scenes import (
    HOLD_OUT_VARIABLE,
    TEST_SEED_BASE,
    SeedFamily,
    family_of,
    make_layout,
    seed_for,
)

ROOT = Path(__file__).resolve().parents[1]
# a literal seed of the test family (2000000 to 2999999, digits grouped or not) where code picks scenes
TEST_SEED = re.compile(r'\b2_?\d{3}_?\d{3}\b')
TEST_FAMILY = re.compile(r'SeedFamily\.TEST\b|--family[\'"]?[,= ]\s*[\'"]?test\b')  # in code or a command line
# the only files that may name the test family: where it is defined, the command that reports on it, and the tests
# of the families themselves
MAY_NAME_THE_TEST_FAMILY = {'src/asr_sim_bridge/asr_sim_bridge/sim/builtin_scenes.py',
                            'src/asr_experiments/asr_experiments/evaluate_cli.py',
                            'src/asr_sim_bridge/test/test_sim_scenes.py', 'test/test_held_out_scenes.py'}


def test_the_suite_refuses_a_test_scene_and_builds_a_validation_one() -> None:
    with pytest.raises(SceneError, match=f'held out while {HOLD_OUT_VARIABLE} is set'):
        make_layout('two_room', seed_for(SeedFamily.TEST, 0))
    assert make_layout('two_room', seed_for(SeedFamily.VALIDATION, 0)).rooms


def test_a_command_the_suite_starts_refuses_a_test_scene_in_one_sentence() -> None:
    result = subprocess.run(['asr_headless', '--scene', 'apartment', '--seed', str(TEST_SEED_BASE + 3), '--no-bag'],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 2, result.stdout[-2000:] + result.stderr[-2000:]
    assert f'Seed {TEST_SEED_BASE + 3} is one of the test scenes Table I reports' in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr


def code_files() -> list[Path]:
    folders = [ROOT / 'test', ROOT / 'bench', ROOT / 'scripts', *ROOT.glob('src/*/test'), *ROOT.glob('src/*/config'),
               *ROOT.glob('src/*/launch')]
    return sorted(f for folder in folders for f in folder.rglob('*') if f.is_file() and f.suffix in
                  {'.py', '.sh', '.yaml', ''} and '__pycache__' not in f.parts)


def test_no_test_benchmark_or_script_picks_a_test_scene() -> None:
    files = code_files()
    assert len(files) > 50
    offenders = []
    for path in files:
        relative = str(path.relative_to(ROOT))
        text = path.read_text(errors='replace')
        if relative not in MAY_NAME_THE_TEST_FAMILY and TEST_FAMILY.search(text):
            offenders.append(f'{relative}: names the test family')
        seeds = [int(s.replace('_', '')) for s in TEST_SEED.findall(text)]
        if relative not in MAY_NAME_THE_TEST_FAMILY and any(family_of(seed) is SeedFamily.TEST for seed in seeds):
            offenders.append(f'{relative}: a test-family seed')
    assert not offenders, offenders


def test_no_shipped_model_learnt_from_a_test_scene() -> None:
    models = sorted(shipped_checkpoints().glob('*.pt'))
    assert models
    for model in models:
        sources = read_checkpoint(model)[1].sources
        assert sources, model
        assert all(family_of(int(source.rpartition(':')[2])) is not SeedFamily.TEST for source in sources), model


def test_every_shipped_model_chosen_by_validation_ran_validation_scenes_only() -> None:
    selections = {model: read_checkpoint(model)[1].selection for model in sorted(shipped_checkpoints().glob('*.pt'))}
    chosen = {model: selection for model, selection in selections.items() if selection is not None}
    if not chosen:
        pytest.skip('no shipped model has its step chosen by asr_select yet')
    for model, selection in chosen.items():
        scene_seeds = [int(episode.split(':')[1]) for episode in selection['episodes']]  # scene:scene_seed:run_seed
        assert scene_seeds, model
        assert all(family_of(seed) is SeedFamily.VALIDATION for seed in scene_seeds), model
