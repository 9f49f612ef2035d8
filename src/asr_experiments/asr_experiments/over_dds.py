"""Episodes over DDS: one long-lived node graph (``explore.launch.yaml``) runs them one after another.

The graph starts with the first episode's settings; each later one is the bridge's
reset_episode (scene, seed, id) after the policy's and skeleton's per-episode
parameters (their seeds) are set over ROS parameter services, which those nodes take
at the next episode. An episode is over when the policy publishes its episode_result
(its map saved in ``maps/<episode id>``). The recorder keeps the whole launch in one
bag, which is split into one bag per episode at the times the resets were asked for
(asr_common.bag.split).

Used by ``asr_collect --over-dds`` and ``asr_evaluate --over-dds``.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path
from typing import Callable, NamedTuple

import rclpy
from asr_msgs.msg import EpisodeResult
from asr_msgs.srv import ResetEpisode
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter

from asr_common import names, node_runtime
from asr_common.bag.repair import is_intact
from asr_common.bag.split import EpisodeStart, split_bag
from asr_common.errors import AsrError
from asr_experiments.settings import LAUNCH, launch_words

EPISODE_TIMEOUT_S = 3600.0  # the longest an episode may take before the run is given up
SERVICE_TIMEOUT_S = 300.0  # for the graph's nodes to come up (they import torch and open3d)
PER_EPISODE_NODES = ('policy', 'skeleton')  # whose parameters may change between episodes


class DdsEpisode(NamedTuple):
    """One episode of the long-lived graph: the bridge's reset and the per-episode node parameters."""

    episode_id: str
    scene: str
    seed: int
    node_params: dict[str, dict[str, object]]  # node (policy, skeleton) -> parameter -> value


class DdsOutcome(NamedTuple):
    """What an episode left: its bag, its saved map's files and the policy's episode_result."""

    bag: Path
    map_files: list[Path]
    result: EpisodeResult
    wall_seconds: float


def launch_overrides(first: DdsEpisode, *, overrides: list[str], folder: Path) -> list[str]:
    """The graph's launch arguments and --param overrides: the user's, then the first episode's, the recorder's
    bag and the maps."""
    own = [f'sim_bridge:scene:={first.scene}', f'sim_bridge:seed:={first.seed}',
           f'sim_bridge:episode_id:={first.episode_id}',
           *[f'{node}:{name}:={value}' for node, params in first.node_params.items() for name, value in params.items()]]
    return [*overrides, *own, 'policy:exit_when_done:=false', f'policy:map_directory:={folder / "maps"}',
            f'episode_recorder:output:={folder / "launch_bag"}']


def run_over_dds(episodes: list[DdsEpisode], *, overrides: list[str], folder: Path,
                 on_result: Callable[[EpisodeResult], None] = lambda _: None) -> list[DdsOutcome]:
    """Run ``episodes`` in one launch whose bag, log and maps go to ``folder``; one outcome each, in order.

    ``on_result`` hears of each episode as it ends. AsrError in one sentence when the graph
    dies or an episode does not end in time; the launch's bag is split all the same.
    """
    folder.mkdir(parents=True, exist_ok=True)
    log = folder / 'launch.log'
    argv = ['asr_launch', *LAUNCH, *launch_words(launch_overrides(episodes[0], overrides=overrides, folder=folder))]
    with log.open('w') as sink:
        launch = subprocess.Popen(argv, stdout=sink, stderr=subprocess.STDOUT, start_new_session=True)
    starts: list[EpisodeStart] = []
    outcomes: list[DdsOutcome] = []
    rclpy.init()
    driver = _Driver(launch, log)
    try:
        for episode in episodes:
            began = time.monotonic()
            starts.append(EpisodeStart(episode.episode_id, 0 if not starts else driver.reset(episode)))
            result = driver.result_of(episode.episode_id)
            outcomes.append(DdsOutcome(folder / episode.episode_id, [Path(f) for f in result.map_files], result,
                                       time.monotonic() - began))
            on_result(result)
    finally:
        node_runtime.destroy(driver.node)
        _stop(launch)
        _split(folder / 'launch_bag', starts, folder=folder)
    return outcomes


def _split(bag: Path, starts: list[EpisodeStart], *, folder: Path) -> None:
    """One bag per episode (one that did not end keeps what was recorded of it), then the launch's bag goes;
    a bag the recorder could not close is left for asr_bag_repair."""
    if starts and is_intact(bag):
        split_bag(bag, starts, folder=folder)
        shutil.rmtree(bag)


def _stop(launch: subprocess.Popen) -> None:
    """Ctrl-C to the launcher, which stops the nodes and the recorder last; killed if it does not end."""
    if launch.poll() is None:
        os.killpg(launch.pid, signal.SIGINT)
    try:
        launch.wait(timeout=120)
    except subprocess.TimeoutExpired:
        os.killpg(launch.pid, signal.SIGKILL)
        launch.wait()


class _Driver:
    """A node that resets the bridge, sets the nodes' parameters and waits for episode results."""

    def __init__(self, launch: subprocess.Popen, log: Path) -> None:
        self.node = rclpy.create_node('over_dds_driver')
        self._launch, self._log = launch, log
        self._results: dict[str, EpisodeResult] = {}
        self.node.create_subscription(EpisodeResult, names.EPISODE_RESULT, self._on_result,
                                      node_runtime.reliable_latched(100))
        self._reset = self.node.create_client(ResetEpisode, 'reset_episode')
        self._params = {n: self.node.create_client(SetParameters, f'/{n}/set_parameters') for n in PER_EPISODE_NODES}

    def _on_result(self, msg: EpisodeResult) -> None:
        self._results[msg.episode_id] = msg

    def result_of(self, episode_id: str) -> EpisodeResult:
        self._spin_until(lambda: episode_id in self._results, EPISODE_TIMEOUT_S, f"episode '{episode_id}' to end")
        return self._results[episode_id]

    def reset(self, episode: DdsEpisode) -> int:
        """Set the episode's parameters, then reset the bridge; the log time (ns) the reset was asked at."""
        for node, params in episode.node_params.items():
            request = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                                        for k, v in params.items()])
            refused = [r.reason for r in self._call(self._params[node], request).results if not r.successful]
            if refused:
                raise AsrError(f"The {node} node refused the parameters of episode '{episode.episode_id}': "
                               f'{refused[0]}.')
        asked = time.time_ns()
        answer = self._call(self._reset, ResetEpisode.Request(episode_id=episode.episode_id, scene=episode.scene,
                                                              seed=episode.seed))
        if not answer.success:
            raise AsrError(f"The bridge refused episode '{episode.episode_id}': {answer.message}.")
        return asked

    def _call(self, client, request):
        self._spin_until(client.service_is_ready, SERVICE_TIMEOUT_S, f'the service {client.srv_name}')
        future = client.call_async(request)
        self._spin_until(future.done, SERVICE_TIMEOUT_S, f'an answer of {client.srv_name}')
        return future.result()

    def _spin_until(self, done: Callable[[], bool], timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not done():
            if self._launch.poll() is not None:
                raise AsrError(f'The node graph ended (exit code {self._launch.returncode}) while waiting for {what}; '
                               f'see {self._log}.')
            if time.monotonic() > deadline:
                raise AsrError(f'Waited {timeout:.0f} s for {what} in vain; see {self._log}.')
            rclpy.spin_once(self.node, timeout_sec=0.1)
