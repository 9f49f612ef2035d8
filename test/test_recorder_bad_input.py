"""The recorder refuses bad configuration with one clear sentence and touches nothing."""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import recorder_argv  # noqa: E402


def run_recorder(output: Path, topics: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        recorder_argv(output=output, topics=topics), capture_output=True, text=True, timeout=60, check=False
    )


def assert_one_clear_error(result: subprocess.CompletedProcess, *phrases: str) -> None:
    text = result.stdout + result.stderr
    assert result.returncode == 2, text
    assert 'Traceback' not in text, text
    fatal = [line for line in text.splitlines() if '[FATAL]' in line]
    assert len(fatal) == 1, text
    for phrase in phrases:
        assert phrase in fatal[0], fatal[0]


@pytest.mark.parametrize(
    ('msgtype', 'phrase'),
    [
        ('nonexistent_msgs/msg/Thing', "no Python package 'nonexistent_msgs'"),
        ('asr_msgs/msg/NoSuchType', "'asr_msgs' has no message 'NoSuchType'"),
        ('sensor_msgs/Image/extra', 'is not a message type name'),
    ],
)
def test_type_that_is_not_installed(tmp_path: Path, msgtype: str, phrase: str) -> None:
    result = run_recorder(tmp_path / 'bag', [f'/x {msgtype}'])
    assert_one_clear_error(result, phrase)
    assert not (tmp_path / 'bag').exists()


def test_unwritable_output_folder(tmp_path: Path) -> None:
    blocker = tmp_path / 'a_file'
    blocker.write_text('not a folder')
    result = run_recorder(blocker / 'bag', ['/x std_msgs/msg/Header'])
    assert_one_clear_error(result, 'Cannot create bag folder', 'is not a writable folder')
    assert blocker.read_text() == 'not a folder'


def test_output_under_a_read_only_filesystem() -> None:
    result = run_recorder(Path('/proc/asr_recorder_test/bag'), ['/x std_msgs/msg/Header'])
    assert_one_clear_error(result, 'Cannot create bag folder')


def test_existing_bag_folder_is_not_overwritten(tmp_path: Path) -> None:
    bag = tmp_path / 'existing'
    bag.mkdir()
    (bag / 'metadata.yaml').write_text('precious: true\n')
    before = hashlib.sha256((bag / 'metadata.yaml').read_bytes()).hexdigest()
    result = run_recorder(bag, ['/x std_msgs/msg/Header'])
    assert_one_clear_error(result, 'already exists')
    assert hashlib.sha256((bag / 'metadata.yaml').read_bytes()).hexdigest() == before
    assert sorted(p.name for p in bag.iterdir()) == ['metadata.yaml']


def test_malformed_topic_entry(tmp_path: Path) -> None:
    result = run_recorder(tmp_path / 'bag', ['only_a_topic_name'])
    assert_one_clear_error(result, "must be '<topic> <package>/msg/<Type>'")
