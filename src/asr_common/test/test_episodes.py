"""Episode boundaries: a new id starts an episode at its first status's stamp; older messages belong to one over."""

from __future__ import annotations

import pytest

from asr_common.episodes import MAX_AHEAD_NS, EpisodeStart, EpisodeWatch, Recent


def test_a_new_id_opens_an_episode_at_its_stamp_and_the_same_or_an_older_status_does_not() -> None:
    watch = EpisodeWatch()
    assert watch.episode_id == '' and not watch.is_over(0)  # before any status nothing is over
    assert watch.on_status(episode_id='a', stamp_ns=100) == EpisodeStart('a', 100, follows=False)
    assert not watch.is_over(50)  # before the first episode's status: its own frames (a driver up first)
    assert watch.on_status(episode_id='a', stamp_ns=200) is None
    assert watch.on_status(episode_id='b', stamp_ns=500) == EpisodeStart('b', 500, follows=True)
    assert watch.on_status(episode_id='a', stamp_ns=300) is None  # a late status of the episode before
    assert watch.episode_id == 'b' and watch.is_over(499) and not watch.is_over(500)


def test_recent_items_are_handed_on_from_a_stamp_and_it_says_when_some_fell_out() -> None:
    recent: Recent[str] = Recent(3)
    for stamp, item in ((1, 'a'), (2, 'b')):
        recent.add(stamp, item)
    assert recent.since(2) == ['b'] and recent.covers(0)
    for stamp, item in ((3, 'c'), (4, 'd')):
        recent.add(stamp, item)
    assert recent.since(0) == ['b', 'c', 'd']
    assert not recent.covers(0) and not recent.covers(2) and recent.covers(3)  # 'a' at 1 fell out


def test_a_new_episode_stamped_far_past_the_newest_message_is_refused_with_the_reason() -> None:
    watch = EpisodeWatch()
    watch.note(10**9)
    with pytest.raises(ValueError, match="episode 'b' stamped 100 s after"):
        watch.on_status(episode_id='b', stamp_ns=101 * 10**9)
    assert watch.current is None
    assert watch.on_status(episode_id='b', stamp_ns=10**9 + MAX_AHEAD_NS) is not None  # within the window
