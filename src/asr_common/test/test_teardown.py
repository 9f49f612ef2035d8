"""The teardown turn: one holder at a time per lock file, a deadline for the waiter, a file per domain."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest

from asr_common import teardown


def test_a_waiter_enters_only_after_the_holder_leaves(tmp_path: Path) -> None:
    lock = tmp_path / 'turn.lock'
    order: list[str] = []
    trying, entered = threading.Event(), threading.Event()

    def waiter() -> None:
        trying.set()
        with teardown.turn(path=lock, wait_s=30.0) as had:
            order.append(f'entered, had={had}')
            entered.set()

    with teardown.turn(path=lock) as had:
        assert had
        thread = threading.Thread(target=waiter)
        thread.start()
        assert trying.wait(30.0)
        order.append('left')
    assert entered.wait(30.0)
    thread.join(30.0)
    assert order == ['left', 'entered, had=True']


def test_a_waiter_past_its_deadline_goes_on_without_the_turn_and_leaves_it_free(tmp_path: Path) -> None:
    lock = tmp_path / 'turn.lock'
    with teardown.turn(path=lock) as had:
        assert had
        with teardown.turn(path=lock, wait_s=0.2) as late:
            assert not late
    for _ in range(3):  # the late waiter's thread gives the lock back when it gets it, and holds nothing
        with teardown.turn(path=lock, wait_s=30.0) as had:
            assert had


def test_each_ros_domain_has_its_own_lock_file(monkeypatch: pytest.MonkeyPatch) -> None:
    assert teardown.lock_path(domain_id='7') != teardown.lock_path(domain_id='8')
    monkeypatch.setenv('ROS_DOMAIN_ID', '7')
    assert teardown.lock_path() == teardown.lock_path(domain_id='7')
    monkeypatch.delenv('ROS_DOMAIN_ID')
    assert teardown.lock_path() == teardown.lock_path(domain_id='0') == teardown.lock_path(domain_id='')
