"""Pairing by stamp: any arrival order gives the same sets, waits are bounded, only what stays incomplete is dropped."""

from __future__ import annotations

import itertools

import pytest

from asr_common.sync import Dropped, Matched, StampSync

MS = 1_000_000
HOLD = 5_000 * MS


def frame_sync(**kwargs) -> StampSync:
    return StampSync(pivot='colour', tolerances={'depth': 10 * MS, 'info': 10 * MS, 'pose': 50 * MS}, hold_ns=HOLD,
                     labels={'info': 'camera info'}, unmatched=('depth',), **kwargs)


FRAME = {'colour': 100 * MS, 'depth': 103 * MS, 'info': 100 * MS, 'pose': 100 * MS}


@pytest.mark.parametrize('order', list(itertools.permutations(FRAME)))
def test_every_arrival_order_gives_the_frame(order: tuple[str, ...]) -> None:
    sync = frame_sync()
    results = []
    for step, topic in enumerate(order):
        results += sync.add(topic, FRAME[topic], f'{topic}@{FRAME[topic]}', now_ns=step * 30 * MS)
    (frame,) = results
    assert isinstance(frame, Matched) and frame.stamp_ns == FRAME['colour']
    assert frame.parts == {topic: f'{topic}@{stamp}' for topic, stamp in FRAME.items()}
    assert sync.pending == 0


def test_a_part_that_comes_late_but_within_the_hold_time_completes_the_frame() -> None:
    sync = frame_sync()
    assert sync.add('colour', 100, 'c', now_ns=0) + sync.add('depth', 100, 'd', now_ns=0) == []
    assert sync.add('pose', 100, 'p', now_ns=0) == []
    assert sync.expire(now_ns=HOLD - 1) == []  # still waiting for its camera info
    (frame,) = sync.add('info', 100, 'i', now_ns=HOLD - 1)
    assert isinstance(frame, Matched)


def test_what_stays_incomplete_past_the_hold_time_is_dropped_with_the_reason() -> None:
    sync = frame_sync()
    sync.add('colour', 100, 'c', now_ns=0)
    sync.add('depth', 100, 'd', now_ns=0)
    sync.add('pose', 100, 'p', now_ns=0)
    (dropped,) = sync.expire(now_ns=HOLD)
    assert isinstance(dropped, Dropped) and 'no camera info has arrived within 5 s' in dropped.reason
    assert set(dropped.parts) == {'colour', 'depth', 'pose'}
    later = [r for topic in FRAME for r in sync.add(topic, 900 * MS, topic, now_ns=HOLD)]
    assert [type(r) for r in later] == [Matched]  # and the dropped frame's depth image is not dropped again


def test_the_nearest_message_wins_and_one_out_of_tolerance_is_a_reason() -> None:
    sync = frame_sync()
    for topic in ('depth', 'info'):
        sync.add(topic, 100 * MS, topic, now_ns=0)
    sync.add('pose', 60 * MS, 'early pose', now_ns=0)  # within 50 ms, but a nearer one may still come
    assert sync.add('colour', 100 * MS, 'c', now_ns=0) == []
    (frame,) = sync.add('pose', 101 * MS, 'near pose', now_ns=0)
    assert frame.parts['pose'] == 'near pose'
    sync.add('colour', 500 * MS, 'c2', now_ns=0)
    sync.add('depth', 500 * MS, 'd2', now_ns=0)
    sync.add('info', 500 * MS, 'i2', now_ns=0)
    (dropped,) = sync.add('pose', 900 * MS, 'far pose', now_ns=0)  # a later pose settles it: too far
    assert isinstance(dropped, Dropped)
    assert 'the nearest pose is 0.399 s away from the colour (at most 0.05 s)' in dropped.reason


def test_a_later_message_decides_only_the_sets_it_settles() -> None:
    sync = frame_sync()
    for topic in ('colour', 'depth', 'pose'):
        sync.add(topic, 100 * MS, topic, now_ns=0)
    second = [sync.add(topic, 400 * MS, topic, now_ns=0) for topic in ('colour', 'depth', 'pose')]
    assert second == [[], [], []]  # frame 400 waits for its camera info
    results = sync.add('info', 100 * MS, 'info', now_ns=0)  # frame 100's camera info decides frame 100 only
    assert [r.stamp_ns for r in results] == [100 * MS] and isinstance(results[0], Matched)
    sync.add('colour', 700 * MS, 'c', now_ns=0)
    (frame,) = sync.add('info', 400 * MS, 'info', now_ns=0)  # frame 700 is still missing its parts
    assert frame.stamp_ns == 400 * MS and sync.pending == 1


def test_a_depth_image_that_no_colour_image_came_for_is_reported_once_passed() -> None:
    sync = frame_sync()
    results = sync.add('depth', 100 * MS, 'orphan', now_ns=0)
    for topic, stamp in FRAME.items():
        results += sync.add(topic, stamp + 300 * MS, topic, now_ns=0)
    orphans = [r for r in results if isinstance(r, Dropped)]
    assert [o.parts for o in orphans] == [{'depth': 'orphan'}] and 'no colour' in orphans[0].reason
    assert sum(isinstance(r, Matched) for r in results) == 1


IN_ORDER = [o for o in itertools.permutations(['colour1', 'depth1', 'colour2', 'depth2'])
            if o.index('colour1') < o.index('colour2') and o.index('depth1') < o.index('depth2')]  # as DDS delivers


@pytest.mark.parametrize('order', IN_ORDER)
def test_two_frames_closer_than_the_slop_each_take_their_own_depth_image(order: tuple[str, ...]) -> None:
    """Colour 4 ms apart, each depth stamped 4 ms after its colour: the second colour shares its stamp with the
    first depth (a simulated robot's last step of a few millimetres, with the driver's depth delay). Each
    topic's messages arrive in order, as one reliable publisher's do; the topics interleave in any way."""
    stamps = {'colour1': 100 * MS, 'depth1': 104 * MS, 'colour2': 104 * MS, 'depth2': 108 * MS}
    sync = frame_sync()
    results = []
    for name in ('info', 'pose'):
        results += sync.add(name, 100 * MS, name, now_ns=0)
        results += sync.add(name, 104 * MS, name, now_ns=0)
    for part in order:
        results += sync.add(part[:-1], stamps[part], part, now_ns=0)
    results += sync.add('colour', 400 * MS, 'later', now_ns=0)  # settles and prunes what came before it
    assert not [r for r in results if isinstance(r, Dropped)]
    pairs = sorted((r.parts['colour'], r.parts['depth']) for r in results if isinstance(r, Matched))
    assert pairs == [('colour1', 'depth1'), ('colour2', 'depth2')]


def test_latest_only_keeps_the_newest_complete_set_and_rematches_a_repeated_stamp() -> None:
    maps = StampSync(pivot='updated', tolerances={'occupancy': 0, 'rois': 0}, hold_ns=HOLD, latest_only=True)
    maps.add('updated', 1, 'u1', now_ns=0)
    maps.add('occupancy', 1, 'o1', now_ns=0)  # rois of update 1 never come (a history of one)
    maps.add('updated', 2, 'u2', now_ns=0)
    maps.add('rois', 2, 'r2', now_ns=0)
    (newest,) = maps.add('occupancy', 2, 'o2', now_ns=0)
    assert newest == Matched(2, {'updated': 'u2', 'occupancy': 'o2', 'rois': 'r2'})
    assert maps.pending == 0 and maps.expire(now_ns=10 * HOLD) == []  # update 1 was superseded, not dropped
    (again,) = maps.add('updated', 2, 'u2 with a drop counted', now_ns=0)
    assert again.parts['updated'] == 'u2 with a drop counted' and again.parts['rois'] == 'r2'


def test_memory_stays_bounded_without_a_pivot() -> None:
    sync = frame_sync(keep=8)
    dropped = [r for k in range(100) for r in sync.add('depth', k, k, now_ns=0)]
    assert len(dropped) == 92 and all('no colour' in d.reason for d in dropped)


def test_a_topic_that_is_not_synchronised_is_refused() -> None:
    with pytest.raises(KeyError):
        frame_sync().add('points', 0, None, now_ns=0)
    with pytest.raises(ValueError):
        StampSync(pivot='a', tolerances={'a': 0}, hold_ns=1)


def test_a_state_topic_gives_each_set_its_latest_message_at_or_before_the_pivot() -> None:
    sync = StampSync(pivot='colour', tolerances={'info': 10 * MS}, states=('info',), hold_ns=HOLD)
    assert sync.add('colour', 100 * MS, 'c1', now_ns=0) == []  # no camera info yet: it waits
    (first,) = sync.add('info', 105 * MS, 'i1', now_ns=0)  # within the slop after it
    assert first.parts['info'] == 'i1'
    (second,) = sync.add('colour', 400 * MS, 'c2', now_ns=0)  # its own info is stalled: the latest one serves
    assert second.parts['info'] == 'i1'
    sync.add('info', 400 * MS, 'i2', now_ns=0)
    sync.add('info', 700 * MS, 'i3', now_ns=0)
    (third,) = sync.add('colour', 500 * MS, 'c3', now_ns=0)
    assert third.parts['info'] == 'i2'  # never one from after the frame


def test_a_set_older_than_every_state_message_is_dropped_at_once() -> None:
    sync = StampSync(pivot='colour', tolerances={'info': 10 * MS}, states=('info',), hold_ns=HOLD,
                     labels={'info': 'camera info', 'colour': 'frame'})
    sync.add('info', 500 * MS, 'late info', now_ns=0)
    (dropped,) = sync.add('colour', 100 * MS, 'c', now_ns=0)
    assert isinstance(dropped, Dropped) and 'no camera info at or before the frame' in dropped.reason
