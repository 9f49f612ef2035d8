"""asr_bag_play under fuzzed steering and fuzzed bag files: every call of its services is answered as a model
of the player says, at once and never by a crash, and the player then plays the rest, each message once; a
damaged bag ends the player with exit code 2 and one sentence that names it, never a traceback or a hang.

The calls come from hypothesis (derandomized): pause, resume, toggle_paused, play_next and
is_paused in any order and number, back to back. The bag's messages lie 1000 s apart, so
that at rate 1 only the calls move the playback. The damaged bags are a small zstd bag cut
at any offset, with any byte of its .mcap or metadata.yaml changed, or emptied. A path that
does not exist, a file that is no bag and a folder without metadata.yaml are in test_bag_play.py.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

import pytest
from hypothesis import Phase, given, settings
from hypothesis import strategies as st
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from std_msgs.msg import String
from std_srvs.srv import Trigger

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from fuzz_bags import string_bag  # noqa: E402
from fuzz_waits import FuzzCounts, fuzz_counts, print_counts, wait_for  # noqa: E402
from graph_fuzz import FUZZ  # noqa: E402
from node_under_test import NodeFixture, Turns, node_and_driver  # noqa: E402
from processes import Running  # noqa: E402
from ros_watch import Watcher  # noqa: E402

TOPIC, MESSAGES = '/fz_played', 400
CALLS = ('pause', 'resume', 'toggle_paused', 'play_next', 'is_paused')
NO_SHRINK = (Phase.explicit, Phase.generate)  # a failure leaves the player and the model apart: shrinking would mislead


class PlayerModel:
    """What the player answers and sends, paused after its first message: the next is 1000 s of bag time away."""

    def __init__(self) -> None:
        self.paused, self.sent = True, 1

    def answer(self, call: str) -> tuple[bool, str]:
        if call == 'play_next':
            if not self.paused:
                return False, 'play_next works only while paused'
            self.sent += 1
            return True, 'next message sent'
        if call == 'is_paused':
            return self.paused, 'paused' if self.paused else 'playing'
        self.paused = {'pause': True, 'resume': False, 'toggle_paused': not self.paused}[call]
        return True, 'paused' if self.paused else 'playing'


class PlayerDriver(Watcher):
    def __init__(self) -> None:
        super().__init__('bag_player_fuzz')
        self.received: list[bytes] = []
        self.node.create_subscription(String, TOPIC, self.received.append,
                                      QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE), raw=True)
        self.clients = {name: self.node.create_client(Trigger, f'/asr_bag_play/{name}') for name in CALLS}


class Player(NamedTuple):
    """A running asr_bag_play, the driver that steers it, its bag, the model of it, and what the tests counted: calls
    (those refused apart), the steps after the fuzz, crashes and hangs."""

    node: Running
    driver: PlayerDriver
    bag: Path
    model: PlayerModel
    counts: FuzzCounts


@contextmanager
def paused_player(folder: Path, bag: Path):
    """A player of ``bag`` paused after its first message."""
    argv = ['asr_bag_play', str(bag), '--rate', '1', '--start-paused', '--wait-for', TOPIC]
    with node_and_driver(argv, log=folder / 'player.log', ready=f"Playing '{TOPIC}'", driver=PlayerDriver,
                         connected=lambda d: all(c.service_is_ready() for c in d.clients.values())) as (node, driver):
        counts = fuzz_counts('calls', 'refused', 'steps_after')
        first = driver.clients['play_next'].call_async(Trigger.Request())
        wait_for(driver, node, counts, lambda: first.done() and len(driver.received) == 1, 'the first message')
        yield Player(node, driver, bag, PlayerModel(), counts)
        print_counts('asr_bag_play steering', counts)


@pytest.fixture(scope='module')
def player(tmp_path_factory) -> NodeFixture[Player]:
    """The player of the steering fuzz; a fresh one once a test has played it to its end."""
    bag = string_bag(tmp_path_factory.mktemp('fuzz') / 'bag', [TOPIC], count=MESSAGES, step_ns=1000 * 10**9)
    with Turns() as turns:
        yield NodeFixture(lambda: paused_player(tmp_path_factory.mktemp('player'), bag), turns)


def call(steered: Player, name: str, *, fuzzed: bool = True) -> Trigger.Response:
    node, driver, _, _, counts = steered
    future = driver.clients[name].call_async(Trigger.Request())
    wait_for(driver, node, counts, future.done, f'the answer to {name}', timeout=30)
    counts['calls' if fuzzed else 'steps_after'] += 1
    return future.result()


@pytest.mark.fuzz
@settings(FUZZ, max_examples=60, phases=NO_SHRINK)
@given(calls=st.lists(st.sampled_from(CALLS), min_size=1, max_size=12))
def test_steering_calls_in_any_order_are_answered_as_the_model_says(player, calls: list[str]) -> None:
    steered = player.running()
    node, driver, _, model, counts = steered
    if model.sent + calls.count('play_next') + 1 >= MESSAGES:
        return  # the rest is the last test's
    for name in calls:
        answer = call(steered, name)
        want = model.answer(name)
        counts['refused'] += not answer.success and name != 'is_paused'
        assert (answer.success, answer.message) == want, f'{name} after {calls}'
    wait_for(driver, node, counts, lambda: len(driver.received) >= model.sent,
             f'message {model.sent} after {calls}', timeout=30)
    assert len(driver.received) == model.sent, f'{len(driver.received)} messages sent, not {model.sent}, after {calls}'


@pytest.mark.fuzz
def test_after_the_calls_the_player_plays_the_rest_once_and_exits(player) -> None:
    if not player.running().counts['calls']:
        test_steering_calls_in_any_order_are_answered_as_the_model_says(player)
    steered = player.running()  # the player exits at its end: the next test's is a fresh one
    node, driver, bag, model, counts = steered
    assert counts['calls'] >= 100 and counts['refused'] > 0, counts
    if not model.paused:
        assert call(steered, 'pause', fuzzed=False).success
    for _ in range(MESSAGES - model.sent):
        assert call(steered, 'play_next', fuzzed=False).message == 'next message sent'
        model.sent += 1
    try:
        assert node.process.wait(timeout=60) == 0, node.output()[-3000:]
    except subprocess.TimeoutExpired:
        counts['hangs'] += 1
        raise AssertionError(f'the player did not exit after its last message:\n{node.output()[-3000:]}') from None
    try:
        driver.spin_until(lambda: len(driver.received) >= MESSAGES, timeout=60)
    except AssertionError:
        raise AssertionError(f'{len(driver.received)} of the {MESSAGES} messages arrived') from None
    with AnyReader([bag]) as reader:
        recorded = [bytes(raw) for _, _, raw in reader.messages()]
    texts = [[deserialize_message(raw, String).data for raw in raws] for raws in (driver.received, recorded)]
    differ = [k for k, (a, b) in enumerate(zip(*texts)) if a != b]
    assert len(driver.received) == len(recorded) and not differ, \
        f'{len(driver.received)} messages received of the {len(recorded)} in the bag; these differ: {differ[:10]}'
    assert all(a[:len(b)] == b for a, b in zip(driver.received, recorded))  # the bag's bytes (DDS may pad them)
    assert f'Played {MESSAGES} messages' in node.output() and 'Traceback' not in node.output()


DAMAGE = ('truncate', 'flip_mcap', 'flip_metadata', 'cut_metadata', 'empty_mcap', 'empty_metadata', 'no_mcap',
          'empty_file')


class SmallBag(NamedTuple):
    """A bag to damage, and what the damaged-bag fuzz counted: bags tried, refused, played, hangs."""

    path: Path
    counts: FuzzCounts


@pytest.fixture(scope='module')
def small_bag(tmp_path_factory):
    """40 messages on each of two topics, 10 ms apart, five to a zstd chunk."""
    counts = fuzz_counts('bags', 'bags_refused', 'bags_played')
    yield SmallBag(string_bag(tmp_path_factory.mktemp('fuzz') / 'small', ['/fz_a', '/fz_b'], count=40,
                              step_ns=10**7), counts)
    print_counts('asr_bag_play damaged bags', counts)


def damaged_copy(bag: Path, how: str, as_file: bool, data) -> Path:
    """A copy of ``bag`` damaged as ``how`` says; the path given to the player (the folder or its .mcap)."""
    copy = bag.parent / 'damaged'
    shutil.rmtree(copy, ignore_errors=True)
    shutil.copytree(bag, copy)
    mcap, metadata = copy / 'small.mcap', copy / 'metadata.yaml'
    target = mcap if how in ('truncate', 'flip_mcap', 'empty_mcap', 'no_mcap') else metadata
    content = bytearray(target.read_bytes())
    if how in ('truncate', 'cut_metadata'):
        content = content[:data.draw(st.integers(0, len(content) - 1))]
    elif how in ('flip_mcap', 'flip_metadata'):
        content[data.draw(st.integers(0, len(content) - 1))] ^= data.draw(st.integers(1, 255))
    elif how in ('empty_mcap', 'empty_metadata', 'empty_file'):
        content = bytearray()
    target.write_bytes(bytes(content))
    if how == 'no_mcap':
        mcap.unlink()
    if how == 'empty_file':
        return mcap
    return mcap if as_file and target == mcap and how != 'no_mcap' else copy


@pytest.mark.slow
@pytest.mark.fuzz
@settings(FUZZ, max_examples=40, phases=NO_SHRINK)
@given(how=st.sampled_from(DAMAGE), as_file=st.booleans(), data=st.data())
def test_a_damaged_bag_ends_the_player_with_one_sentence_that_names_it(small_bag: SmallBag, how: str, as_file: bool,
                                                                      data) -> None:
    counts = small_bag.counts
    given_path = damaged_copy(small_bag.path, how, as_file, data)
    counts['bags'] += 1
    try:
        result = subprocess.run(['asr_bag_play', str(given_path), '--rate', '1000'], capture_output=True, text=True,
                                timeout=60)
    except subprocess.TimeoutExpired:
        counts['hangs'] += 1
        raise AssertionError(f'the player ran 60 s on a bag damaged as {how}') from None
    assert 'Traceback' not in result.stderr, result.stderr[-3000:]
    if result.returncode == 2:
        counts['bags_refused'] += 1
        sentences = [line for line in result.stderr.splitlines() if line.startswith('asr_bag_play:')]
        assert len(sentences) == 1 and str(given_path) in sentences[0], result.stderr[-3000:]
        return
    assert result.returncode == 0, result.stderr[-3000:]  # a change the bag does not depend on (or said so)
    counts['bags_played'] += 1
    assert f"Played {40 * result.stderr.count('Playing')} messages" in result.stderr, result.stderr[-3000:]
