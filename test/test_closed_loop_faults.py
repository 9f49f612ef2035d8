"""Bad input to the closed loop over real DDS: a node dies, a graph has no candidates, the bridge refuses a goal,
the scoring service answers late or never.

Each ends the episode with its reason (or costs it only time) and leaves a closed, readable bag.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from asr_msgs.srv import ScoreViewpoints
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.task import Future

sys.path.insert(0, str(Path(__file__).resolve().parent / 'support'))
from loop import PATIENT, SMALL, launch_argv, read_bag  # noqa: E402
from processes import start, stop, wait_for_written  # noqa: E402

pytestmark = pytest.mark.slow  # whole episodes: minutes on two cores

from asr_common.bag.repair import count_written  # noqa: E402


def launch_words(bag: Path, *extra: str) -> list[str]:
    return launch_argv('explore.launch.yaml', *SMALL, f'episode_recorder:output:={bag}', *PATIENT, *extra)


@pytest.mark.faults
@pytest.mark.parametrize('victim', ['skeleton', 'sim_bridge', 'mapping', 'policy', 'episode_recorder'])
def test_a_node_killed_mid_episode_stops_the_episode_is_named_and_the_bag_keeps_what_it_held(
        tmp_path: Path, victim: str) -> None:
    bag = tmp_path / 'episode'
    launch = start(launch_words(bag), log=tmp_path / 'launch.log')
    try:
        # Two graphs and requests and a record on disk before the kill: a sample still in flight to the
        # recorder when its writer is killed can be lost, one it has received must not be. The first record
        # follows the second graph (it waits to learn whether the step completed the reconstruction), so it
        # is waited for, not assumed.
        wanted = {'/graph': 2, '/decision_request': 2, '/decision_record': 1}
        wait_for_written(launch, bag, wanted, timeout=600)
        on_disk = count_written(bag)
        pid = int(re.search(rf"started '{victim}' \(pid (\d+)\)", launch.output()).group(1))
        os.kill(pid, signal.SIGKILL)
        assert launch.process.wait(timeout=120) != 0
    finally:
        stop(launch)
    assert f"node '{victim}' died" in launch.output()
    if victim == 'episode_recorder':  # nobody closed the bag: the repair gives back its complete chunks
        assert not (bag / 'metadata.yaml').exists()
        repaired = subprocess.run(['asr_bag_repair', str(bag)], capture_output=True, text=True, timeout=120,
                                  check=False)
        assert repaired.returncode == 0, repaired.stderr
    topics = read_bag(bag)  # closed by the recorder, stopped last, or repaired
    assert all(len(topics.get(topic, [])) >= count for topic, count in on_disk.items()), (on_disk, topics.keys())
    assert len(topics['/graph']) >= 2 and len(topics['/decision_request']) >= 2
    assert len(topics['/decision_record']) >= 1
    kept = 'repaired' if victim == 'episode_recorder' else 'closed'
    print(f'{victim} killed: {sum(on_disk.values())} messages on disk then, '
          f'{sum(len(m) for m in topics.values())} in the {kept} bag')


def ended_episode(tmp_path: Path, *extra: str) -> tuple[str, dict[str, list]]:
    """The log and the bag of an episode that is expected to end by itself (exit 0)."""
    bag = tmp_path / 'episode'
    result = subprocess.run(launch_words(bag, *extra), capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 0, result.stdout[-3000:]
    return result.stdout, read_bag(bag)


def test_a_graph_without_candidates_ends_the_episode_with_its_reason(tmp_path: Path) -> None:
    # No scoring service under that name: the skeleton node publishes a graph without candidates.
    log, topics = ended_episode(tmp_path, 'skeleton:score_service:=no_such_service')
    assert 'Episode over after 1 steps: the graph offers no reachable viewpoint' in log
    assert 'no_such_service service is not up' in log and 'asking again (2 of 2)' in log
    assert len(topics['/graph']) == 3  # asked for again twice (partial_retries)
    assert all(g.partial and not g.candidate_nodes.size for g in topics['/graph'])
    assert '/decision_record' not in topics


def test_a_goal_the_bridge_refuses_ends_the_episode_with_its_reason(tmp_path: Path) -> None:
    # A one-frame budget: the bridge refuses the first plan, since taking it would need frames.
    log, topics = ended_episode(tmp_path, 'sim_bridge:frame_budget:=1')
    assert 'Rejected path: the frame budget of 1 frames is spent' in log
    assert 'Episode over after 1 steps: the frame budget of 1 frames is spent' in log
    record, = topics['/decision_record']
    assert record.travel_cost == 0.0 and not record.terminal
    assert topics['/episode_status'][-1].message.startswith('rejected path')


class SlowScoring:
    """score_viewpoints as a slow or lost service: it forwards each request to the mapping node, but answers the
    second never and the third only once the fourth has come (after the skeleton gave up on the third)."""

    def __init__(self) -> None:
        self.node = rclpy.create_node('slow_scoring')
        self.requests = 0
        calls = ReentrantCallbackGroup()  # a request held open must not hold back the others or the answers
        self._client = self.node.create_client(ScoreViewpoints, 'score_viewpoints', callback_group=calls)
        self.node.create_service(ScoreViewpoints, 'slow_score', self._serve, callback_group=calls)
        self._late = Future()

    async def _serve(self, request, _response):
        self.requests += 1
        number = self.requests
        if number == 2:
            await Future()  # never done: no answer
        if number == 3:
            await self._late
        if number >= 4:
            self._late.set_result(True)  # the third is answered now, too late
        return await self._client.call_async(request)


@pytest.mark.faults
def test_a_scoring_service_that_answers_late_or_never_costs_the_episode_only_time(tmp_path: Path) -> None:
    bag = tmp_path / 'episode'
    rclpy.init()
    scoring = SlowScoring()
    executor = SingleThreadedExecutor()
    executor.add_node(scoring.node)
    launch = start(launch_words(bag, 'skeleton:score_service:=slow_score', 'skeleton:scoring_timeout:=5.0',
                                'policy:partial_retries:=5', 'sim_bridge:frame_budget:=8'), log=tmp_path / 'launch.log')
    try:
        deadline = time.monotonic() + 900
        while launch.process.poll() is None:  # the episode ends by itself
            assert time.monotonic() < deadline, f'the episode did not end:\n{launch.output()[-3000:]}'
            executor.spin_once(timeout_sec=0.1)
    finally:
        stop(launch)
        executor.shutdown()
        scoring.node.destroy_node()
        rclpy.try_shutdown()
    log = launch.output()
    assert launch.process.returncode == 0 and 'Traceback' not in log, log[-3000:]
    timed_out = log.count('scoring failed (no answer within 5 s)')
    assert timed_out >= 2 and 'asking again (2 of 5)' in log  # the lost one and the late one
    assert 'the frame budget of 8 frames is spent' in log and scoring.requests >= 4
    topics = read_bag(bag)
    assert topics['/episode_status'][-1].frames_used == 8
    steps = [r.step_id for r in topics['/decision_record']]
    assert steps == list(range(1, len(steps) + 1)) and len(steps) >= 2
    print(f'scoring late or never: {scoring.requests} scoring requests, {timed_out} timed out, {len(steps)} decisions, '
          '8 frames')
