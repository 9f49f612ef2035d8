"""The evaluation's episodes over DDS: each method's in one long-lived node graph (asr_evaluate --over-dds).

A method may change any node's settings (a learned one its model file, an ablation the
skeleton's graph kind), so each method gets its own launch; within it, the scenes and
run seeds are the bridge's resets and the policy's and skeleton's seeds (asr_experiments.over_dds).
Each row is measured as the headless one is (``evaluation.episode_row``), from the
episode's bag (its camera poses, decision records and last status) and its saved map.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Iterator

from asr_common import names
from asr_common.bag.reading import open_bag
from asr_common.errors import AsrError
from asr_common.ros_convert import pose_from_msg
from asr_experiments.evaluation import EpisodeFacts, EpisodeRow, Job, episode_id, episode_row, job_scene
from asr_experiments.over_dds import DdsEpisode, DdsOutcome, run_over_dds

TOPICS = ('/' + names.CAMERA_POSE, '/' + names.DECISION_RECORD, '/' + names.EPISODE_STATUS)


def run_jobs_over_dds(all_jobs: list[Job], *, folder: Path,
                      on_result: Callable[[object], None] = lambda _: None) -> Iterator[EpisodeRow]:
    """Rows method by method, each method's episodes in one launch whose bags and maps go to ``folder/<method>``."""
    for method in dict.fromkeys(j.method for j in all_jobs):
        mine = [j for j in all_jobs if j.method == method]
        episodes = [DdsEpisode(episode_id(j), j.scene, j.scene_seed,
                               {'policy': {'seed': j.run_seed}, 'skeleton': {'seed': j.run_seed}}) for j in mine]
        outcomes = run_over_dds(episodes, overrides=list(mine[0].overrides), folder=folder / method,
                                on_result=on_result)
        for job, outcome in zip(mine, outcomes):
            yield _row(job, outcome)


def _row(job: Job, outcome: DdsOutcome) -> EpisodeRow:
    from asr_mapping.ply import read_ply  # noqa: PLC0415 - torch, only once there is a map to read
    maps = [f for f in outcome.map_files if f.suffix == '.ply']
    if not maps:
        raise AsrError(f"Episode '{outcome.result.episode_id}' left no saved map; see {outcome.bag.parent}/launch.log.")
    topics = _read(outcome.bag)
    last = topics[TOPICS[2]][-1]
    facts = EpisodeFacts(frames=outcome.result.frames_used, terminal=outcome.result.terminal,
                         path_length=last.path_length, records=topics[TOPICS[1]],
                         poses=[pose_from_msg(m.pose) for m in topics[TOPICS[0]]], surfels=read_ply(maps[0]),
                         wall_seconds=outcome.wall_seconds)
    return episode_row(job, facts, scene=job_scene(job))


def _read(bag: Path) -> dict[str, list]:
    topics: dict[str, list] = {t: [] for t in TOPICS}
    with open_bag(bag) as reader:
        wanted = [c for c in reader.connections if c.topic in TOPICS]
        for connection, _, raw in reader.messages(connections=wanted) if wanted else ():
            topics[connection.topic].append(reader.deserialize(raw, connection.msgtype))
    if not topics[TOPICS[0]] or not topics[TOPICS[2]]:
        raise AsrError(f"The bag '{bag}' holds no camera pose or episode status.")
    return topics
