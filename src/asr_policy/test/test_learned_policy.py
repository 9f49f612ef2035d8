"""The learned policy: a tiny untrained actor saved by training's own checkpoint writer, loaded as ``learned``.

Its choice is the argmax of the actor's logits over the reachable candidates; graphs with NaN features
or no reachable candidate end as for the other policies; a missing, damaged, mismatched or wrongly
kinded model file stops the node or the headless run at start-up, in one sentence with exit code 2.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from asr_msgs.msg import EpisodeStatus, TopoGraph
from geometry_msgs.msg import Point, PoseStamped
from std_msgs.msg import Header

from asr_common.errors import ConfigError
from asr_common.geometry import camera_pose
from asr_common.graph_layout import FEATURE_DIM, NodeType
from asr_common.ros_convert import pose_msg
from asr_policy.choice import Observation
from asr_policy.learned.batch import collate
from asr_policy.learned.inference import LearnedPolicy
from asr_policy.learned.model_file import CheckpointError
from asr_policy.learned.network import Actor
from asr_policy.learned.shipped import shipped_checkpoints
from asr_policy.loop import Move, PolicyLoop
from asr_policy.observation import observation
from asr_policy.params import LoopConfig
from asr_policy.paths import reach_from
from asr_policy.policies import GraphKindError, make_policy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from learned_models import save_model  # noqa: E402

SKELETON, CANDIDATES = 3, 6
@pytest.fixture(scope='module', params=[False, True], ids=['no_injection', 'injection'])
def model(request, tmp_path_factory) -> tuple[Path, Actor]:
    path = tmp_path_factory.mktemp('model') / 'model.pt'
    return path, save_model(path, injection=request.param)


def synthetic(rng: np.random.Generator, *, cut: tuple[int, ...] = ()) -> Observation:
    """Robot 0 - skeleton 1..3 in a chain, candidates 4..9 off the skeleton; candidates in ``cut`` hang off nothing."""
    skeleton = np.c_[np.arange(1, SKELETON + 1), np.zeros(SKELETON), np.zeros(SKELETON)]
    anchors = rng.integers(1, SKELETON + 1, size=CANDIDATES)
    candidates = skeleton[anchors - 1] + np.c_[rng.uniform(-1, 1, (CANDIDATES, 2)), np.ones(CANDIDATES)]
    positions = np.vstack([np.zeros((1, 3)), skeleton, candidates])
    edges = [[k, k + 1] for k in range(SKELETON)]
    edges += [[a, SKELETON + 1 + c] for c, a in enumerate(anchors) if c not in cut]
    edges = np.array(edges)
    lengths = np.linalg.norm(positions[edges[:, 0]] - positions[edges[:, 1]], axis=1)
    types = [NodeType.ROBOT] + [NodeType.SKELETON] * SKELETON + [NodeType.VIEWPOINT] * CANDIDATES
    seen = observation(positions=positions, features=rng.uniform(size=(len(positions), FEATURE_DIM)), edges=edges,
                       lengths=lengths, candidate_nodes=np.arange(SKELETON + 1, SKELETON + 1 + CANDIDATES),
                       exploration=rng.uniform(size=CANDIDATES), exploitation=rng.uniform(size=CANDIDATES),
                       robot_node=0, types=types)
    return seen._replace(bev=rng.uniform(size=(10, 128, 128)).astype(np.float32))


def actor_logits(actor: Actor, seen: Observation) -> np.ndarray:
    """The logits of the actor that was saved, on the collated graph (the reference the policy must match)."""
    with torch.no_grad():
        return actor(collate([seen], bev_size=actor.config.bev_size)).logits[0].double().numpy()


def test_the_choice_is_the_argmax_of_the_actors_logits_over_the_reachable_candidates(model) -> None:
    path, actor = model
    policy = make_policy('learned', checkpoint=str(path))
    assert isinstance(policy, LearnedPolicy) and policy.name == 'learned' and policy.graph_kind == 'skeleton3d'
    rng, picks = np.random.default_rng(0), set()
    for _ in range(8):
        seen = synthetic(rng, cut=(int(rng.integers(CANDIDATES)),))
        reachable = np.isfinite(reach_from(0, len(seen.positions), seen.edges, seen.lengths).distances[
            seen.candidate_nodes])
        expected = actor_logits(actor, seen)
        choice = policy.choose(seen, rng=np.random.default_rng(0))
        assert np.allclose(choice.scores[reachable], expected[reachable], atol=1e-5)
        assert np.all(choice.scores[~reachable] == -np.inf)
        best = int(np.argmax(np.where(reachable, expected, -np.inf)))
        assert choice.candidate == best and choice.node == seen.candidate_nodes[best]
        assert choice.path_length == pytest.approx(reach_from(0, len(seen.positions), seen.edges,
                                                              seen.lengths).distances[choice.node])
        # Cut off the chosen candidate: it is not picked again, the best of the rest is.
        keep = ~np.isin(seen.edges, [choice.node]).any(1)
        other = policy.choose(seen._replace(edges=seen.edges[keep], lengths=seen.lengths[keep]),
                              rng=np.random.default_rng(0))
        reachable[best] = False
        assert other.scores[best] == -np.inf and other.candidate == int(np.argmax(np.where(reachable, expected,
                                                                                          -np.inf)))
        picks.add(best)
    assert len(picks) > 1  # the logits, not the candidate order, decide


def test_the_bev_enters_only_a_network_with_injection_and_a_missing_one_is_all_zero(model) -> None:
    path, actor = model
    policy = LearnedPolicy.load(path)
    seen = synthetic(np.random.default_rng(3))
    without = policy.logits(seen._replace(bev=None))
    zeros = actor_logits(actor, seen._replace(bev=np.zeros((10, 128, 128), np.float32)))
    assert np.allclose(without, zeros, atol=1e-6)
    differs = not np.allclose(policy.logits(seen), without, atol=1e-6)
    assert differs == actor.config.bev_injection


def test_nan_features_and_no_reachable_candidate_end_as_for_the_other_policies(model) -> None:
    path, _ = model
    learned = LearnedPolicy.load(path)
    others = [make_policy(name) for name in ('activegs', 'nearest_frontier', 'random')]
    seen = synthetic(np.random.default_rng(5))
    broken = seen._replace(features=np.where(np.random.default_rng(6).uniform(size=seen.features.shape) < 0.3,
                                             np.nan, seen.features))
    choice = learned.choose(broken, rng=np.random.default_rng(0))
    # NaN features are read as 0, as in training: the same choice as on the graph with zeros there.
    assert choice.candidate == learned.choose(broken._replace(features=np.nan_to_num(broken.features, nan=0.0)),
                                              rng=np.random.default_rng(0)).candidate
    assert choice.candidate >= 0 and all(p.choose(broken, rng=np.random.default_rng(0)).candidate >= 0 for p in others)

    stranded = synthetic(np.random.default_rng(7), cut=tuple(range(CANDIDATES)))
    empty = seen._replace(candidate_nodes=np.zeros(0, np.int64), exploration=np.zeros(0), exploitation=np.zeros(0),
                          visible_frontiers=np.zeros(0))
    for graph in (stranded, empty):
        for policy in (learned, *others):
            choice = policy.choose(graph, rng=np.random.default_rng(0))
            assert (choice.candidate, choice.node) == (-1, -1) and np.isnan(choice.path_length), policy.name
            assert len(choice.scores) == len(graph.candidate_nodes) and np.all(choice.scores == -np.inf)


def test_without_a_model_file_the_learned_policy_runs_the_shipped_full_model() -> None:
    policy = make_policy('learned')
    assert Path(policy.source) == shipped_checkpoints() / 'learned.pt'
    assert policy.graph_kind == 'skeleton3d' and policy.checkpoint.network.bev_injection and policy.checkpoint.mmd


def test_a_missing_damaged_or_mismatched_model_file_is_refused_where_the_policy_is_made(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match='does not exist'):
        make_policy('learned', checkpoint=str(tmp_path / 'none.pt'))
    (tmp_path / 'damaged.pt').write_bytes(b'not a model at all')
    with pytest.raises(CheckpointError, match='is damaged or not a model'):
        make_policy('learned', checkpoint=str(tmp_path / 'damaged.pt'))
    save_model(tmp_path / 'good.pt', injection=False)
    state = torch.load(tmp_path / 'good.pt', weights_only=True)
    for key, value, phrase in (('version', 99, 'format version 99'), ('feature_dim', 9, 'expects 9 node features')):
        torch.save({**state, key: value}, tmp_path / 'bad.pt')
        with pytest.raises(CheckpointError, match=phrase):
            make_policy('learned', checkpoint=str(tmp_path / 'bad.pt'))
    with pytest.raises(ConfigError, match="Unknown device 'tpu'"):
        make_policy('learned', checkpoint=str(tmp_path / 'good.pt'), device='tpu')


def test_a_model_of_another_graph_kind_is_refused_by_the_loop(tmp_path: Path) -> None:
    save_model(tmp_path / 'model.pt', injection=False)
    config = LoopConfig(policy='learned', seed=0, epsilon=0.0, max_stalled=5, completion_share=0.01, step=0.3,
                        checkpoint=str(tmp_path / 'model.pt'))
    with pytest.raises(GraphKindError, match='trained on skeleton3d graphs'):  # the node's graph_kind, at start-up
        PolicyLoop(config._replace(graph_kind='voronoi2d'), header=Header)
    # A skeleton whose graph_kind differs from the node's setting: the loop refuses its first graph.
    loop = PolicyLoop(config, header=Header)
    loop.on_pose(PoseStamped(pose=pose_msg(camera_pose(np.zeros(3), yaw=0.0))))
    loop.on_status(EpisodeStatus(episode_id='e', frames_used=1, frame_budget=10))
    graph = TopoGraph(step_id=1, graph_kind='voronoi2d', node_positions=[Point(), Point(x=1.0)], node_types=[2, 1],
                      node_features=[0.0] * 20, edge_sources=[0], edge_targets=[1], edge_lengths=[1.0],
                      candidate_nodes=[1], candidate_poses=[pose_msg(camera_pose(np.array([1.0, 0, 0]), yaw=0.0))],
                      candidate_exploration=[0.5], candidate_exploitation=[0.1], robot_node=0)
    with pytest.raises(GraphKindError, match='but the skeleton makes voronoi2d graphs'):
        loop.on_graph(graph, None)
    graph.graph_kind = 'skeleton3d'
    assert any(isinstance(action, Move) for action in loop.on_graph(graph, None))


def run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(list(argv), capture_output=True, text=True, timeout=300, check=False)


def test_the_policy_node_exits_2_at_start_up_for_a_missing_model_file() -> None:
    result = run('policy', '--ros-args', '-p', 'policy:=learned', '-p', 'checkpoint:=/nonexistent')
    assert result.returncode == 2, result.stderr
    fatal = [line for line in (result.stdout + result.stderr).splitlines() if 'FATAL' in line]
    assert len(fatal) == 1 and "The model file '/nonexistent' does not exist." in fatal[0]
