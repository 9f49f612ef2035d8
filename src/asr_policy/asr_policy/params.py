"""The policy node's parameters and the typed configuration of its loop (no rclpy)."""

from __future__ import annotations

from typing import Any, NamedTuple

from asr_common import names
from asr_common.node_params import Param

PARAMS = {
    'policy': Param('activegs', 'activegs, nearest_frontier, random or learned (the trained network of checkpoint)'),
    'checkpoint': Param('', "the learned policy's model file (asr_train's policy.pt, model.pt or a "
                        'checkpoint_<step>.pt; empty: the shipped full model); read and checked at start-up'),
    'graph_kind': Param('skeleton3d', "the skeleton's graph_kind (skeleton3d or voronoi2d): a learned model trained "
                        'on another kind is refused at start-up'),
    'device': Param('cpu', "where the learned policy's network runs: cpu, cuda or auto (cuda when torch sees one)"),
    'seed': Param(0, "seed of the policy's random choices"),
    'epsilon': Param(0.0, 'exploration noise: the share of decisions that take a random reachable candidate'),
    'map_directory': Param('', 'when set, have the mapping node save the map there once the episode is over'),
    'exit_when_done': Param(True, 'exit once the episode is over (and its map saved); false: stay for the next '
                            "episode the bridge's reset_episode starts, each map in map_directory/<episode id>"),
    'save_service': Param(names.SAVE_MAP, "the mapping node's save_map service"),
    'updated_topic': Param(names.MAP_UPDATED, "the mapping node's map_updated (saving waits for every frame)"),
    'path_term': Param('rate', "activegs: 'rate' (utility per frame the trip spends, U / (1 + L / step)) or 'sum' "
                       "(ActiveGS's U / sum U - 0.5 L / sum L, where each metre weighs less the more far candidates "
                       'there are)'),
    'max_stalled': Param(5, 'end the episode after this many motions in a row that took no frame (refused, blocked)'),
    'completion_share': Param(0.01, 'a candidate is a viewpoint while this share of its rays ends in unknown space; '
                              'none reachable: the reconstruction is complete'),
    'transit_heading': Param('travel', "where the camera looks on the way: 'travel' (along the path, turning to "
                             "the goal's view on the last stretch), 'goal' (the goal's view from the start) or "
                             "'lookout' (at each node, the view of a nearby candidate that sees much unexplored "
                             'space)'),
    'retreat_distance': Param(1.0, 'metres to back up along the trail when every viewpoint lies behind a way found '
                              'blocked (0: end the episode there)'),
    'blocked_cone': Param(30.0, "degrees around a first step found blocked within which every way from the same place "
                          'is closed too (0: only the blocked segment)'),
    'blocked_radius': Param(0.25, 'metres around a place a step was blocked at within which no edge is taken again '
                            'while another viewpoint is left (0: none)'),
    'step': Param(0.3, "metres per robot step (the bridge's): how much of a path blocked at once is avoided"),
    'threads': Param(1, 'torch, OpenMP and BLAS threads (the node idles while the others map and score)'),
    'map_frame': Param(names.MAP_FRAME, 'frame of the requests, plans and goals'),
    'status_topic': Param(names.EPISODE_STATUS, "the bridge's (or robot's) episode status"),
    'pose_topic': Param(names.CAMERA_POSE, 'camera pose'),
    'graph_topic': Param(names.GRAPH, "the skeleton node's graphs"),
    'bev_topic': Param(names.BEV, "the skeleton's BEV, paired with the graph by step id"),
    'bev_timeout': Param(10.0, 'seconds a complete graph waits for its BEV (either may arrive first) before the policy '
                         'decides on the graph alone'),
    'graph_timeout': Param(300.0, 'seconds to wait for the graph of a request before asking for it again (0: wait '
                           'for ever): an answer lost on the way or dropped as malformed is asked for once more; '
                           "longer than the skeleton's map_timeout plus its scoring_timeout (120 + 30 s), which "
                           'it may wait legitimately'),
    'partial_retries': Param(2, 'times to ask again for the graph of a step when a partial graph (the scoring '
                             'service down or slow, the map late) offers no viewpoint, before the episode ends there'),
    'request_topic': Param(names.DECISION_REQUEST, 'decision requests out'),
    'plan_topic': Param(names.PLAN, 'the path along the graph, ending on the goal: what the bridge follows'),
    'goal_topic': Param('goal', 'the chosen camera pose alone (remap to goal_pose for a base that plans its own path)'),
    'record_topic': Param(names.DECISION_RECORD, 'decision records out (choice, scores, eq. (1) terms, timing)'),
    'result_topic': Param(names.EPISODE_RESULT, "each episode's end out (why, frames, the map's files)"),
}


class LoopConfig(NamedTuple):
    """What the decision loop needs of the node's parameters."""

    policy: str
    seed: int
    epsilon: float
    max_stalled: int
    completion_share: float
    step: float
    transit_heading: str = 'travel'
    retreat_distance: float = 1.0
    blocked_cone: float = 30.0  # degrees
    blocked_radius: float = 0.25  # metres
    checkpoint: str = ''  # the learned policy's model file
    device: str = 'cpu'  # the learned policy's torch device: cpu, cuda or auto
    graph_kind: str = 'skeleton3d'  # the skeleton's graph kind, which a learned model must have been trained on
    path_term: str = 'rate'  # activegs: rate (utility per frame spent) or sum (ActiveGS's normalisation)
    graph_timeout: float = 300.0  # seconds before a request whose graph has not come is sent again (0: never)
    partial_retries: int = 2  # requests again for a step whose partial graph offers no viewpoint


def loop_config(p: dict[str, Any]) -> LoopConfig:
    """The loop's configuration from the node's parameter values."""
    return LoopConfig(policy=p['policy'], seed=p['seed'], epsilon=p['epsilon'], max_stalled=p['max_stalled'],
                      completion_share=p['completion_share'], step=p['step'],
                      transit_heading=p['transit_heading'], retreat_distance=p['retreat_distance'],
                      blocked_cone=p['blocked_cone'], blocked_radius=p['blocked_radius'],
                      checkpoint=p['checkpoint'], device=p['device'], graph_kind=p['graph_kind'],
                      path_term=p['path_term'], graph_timeout=p['graph_timeout'],
                      partial_retries=p['partial_retries'])
