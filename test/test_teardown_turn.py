"""A stopping node destroys its DDS participant in its turn (asr_common.teardown), or after 5 s without it."""

from __future__ import annotations

import sys
from pathlib import Path

from asr_common import teardown

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from processes import start, stop, wait_for_text  # noqa: E402


def test_a_node_waits_for_the_domains_teardown_turn_then_stops_cleanly_without_it(tmp_path: Path) -> None:
    skeleton = start(['skeleton'], log=tmp_path / 'skeleton.log')
    try:
        wait_for_text(skeleton, 'Skeleton graphs', timeout=60)
        with teardown.turn() as had:  # this test's ROS domain, as the node's
            assert had
            code = stop(skeleton, timeout=60)
    finally:
        stop(skeleton)
    assert code == 0, skeleton.output()
    assert f'held the DDS teardown turn for {teardown.TURN_WAIT_S:.0f} s' in skeleton.output()


def test_a_node_whose_turn_is_free_stops_without_a_warning(tmp_path: Path) -> None:
    skeleton = start(['skeleton'], log=tmp_path / 'skeleton.log')
    try:
        wait_for_text(skeleton, 'Skeleton graphs', timeout=60)
    finally:
        code = stop(skeleton, timeout=60)
    assert code == 0, skeleton.output()
    assert 'teardown turn' not in skeleton.output()
