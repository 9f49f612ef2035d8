"""The BEV-augmented graph network on synthetic padded batches: shapes, masks, invariances, gradients."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from asr_common.graph_layout import NodeType
from asr_policy.choice import Observation
from asr_policy.learned.batch import BEV_SIZE, collate
from asr_policy.learned.network import (
    MASKED_LOGIT,
    Actor,
    Critic,
    GraphEncoder,
    LinearGlobalAttention,
    NetworkConfig,
    normalised_adjacency,
    parameter_count,
)

TOLERANCE = 1e-5


@pytest.fixture(autouse=True)
def one_thread() -> None:
    torch.set_num_threads(1)


def synthetic(rng: np.random.Generator, nodes: int, candidates: int, *, cut: int = 0) -> Observation:
    """A random tree plus chords with the robot at node 0; the last ``cut`` nodes form a component of their own."""
    connected = nodes - cut
    edges = [[int(rng.integers(i)), i] for i in range(1, connected)]
    edges += [[int(rng.integers(connected, i)), i] for i in range(connected + 1, nodes)]
    for _ in range(nodes // 4):
        a, b = sorted(rng.choice(connected, 2, replace=False)) if connected > 1 else (0, 0)
        if a != b:
            edges.append([int(a), int(b)])
    pool = np.arange(connected, nodes) if cut else np.arange(1, nodes)
    chosen = rng.choice(pool, min(candidates, len(pool)), replace=False).astype(np.int64)
    types = np.full(nodes, int(NodeType.SKELETON), np.int64)
    types[chosen] = int(NodeType.VIEWPOINT)
    types[0] = int(NodeType.ROBOT)
    k = len(chosen)
    return Observation(positions=rng.uniform(-5, 5, (nodes, 3)), features=rng.normal(size=(nodes, 10)),
                       edges=np.array(edges, np.int64).reshape(-1, 2), lengths=np.ones(len(edges)),
                       candidate_nodes=chosen, exploration=np.zeros(k), exploitation=np.zeros(k),
                       visible_frontiers=np.zeros(k), robot_node=0,
                       bev=rng.uniform(size=(10, 128, 128)).astype(np.float32), types=types)


def permuted(observation: Observation, order: np.ndarray) -> Observation:
    """The same graph with old node ``order[i]`` renumbered as node i."""
    new_index = np.empty_like(order)
    new_index[order] = np.arange(len(order))
    return observation._replace(positions=observation.positions[order], features=observation.features[order],
                                types=observation.types[order], edges=new_index[observation.edges],
                                candidate_nodes=new_index[observation.candidate_nodes],
                                robot_node=int(new_index[observation.robot_node]))


def models(config: NetworkConfig = NetworkConfig()) -> tuple[Actor, Critic]:
    torch.manual_seed(0)
    return Actor(config).eval(), Critic(config).eval()


def test_output_shapes_for_a_padded_batch_of_different_graphs() -> None:
    rng = np.random.default_rng(0)
    batch = collate([synthetic(rng, n, k) for n, k in ((5, 2), (17, 6), (40, 11))])
    actor, critic = models()
    acted, judged = actor(batch), critic(batch)
    assert acted.logits.shape == (3, 11) and judged.q1.shape == (3, 11) and judged.q2.shape == (3, 11)
    assert judged.v.shape == (3,) and acted.embeddings.graph.shape == (3, 64)
    assert acted.embeddings.before.shape == acted.embeddings.after.shape == (3, 40, 64)
    assert (acted.logits[0, 2:] == MASKED_LOGIT).all() and (judged.q1[1, 6:] == 0).all()
    assert (acted.logits[batch.candidate_mask].abs() <= 10).all()
    assert all(torch.isfinite(t).all() for t in (*judged[:3], *acted.embeddings))


def test_a_graph_gives_the_same_outputs_alone_and_padded_into_a_batch() -> None:
    rng = np.random.default_rng(1)
    small, large = synthetic(rng, 9, 3), synthetic(rng, 60, 15)
    actor, critic = models()
    with torch.no_grad():
        alone_a, alone_c = actor(collate([small])), critic(collate([small]))
        both = collate([large, small])
        batched_a, batched_c = actor(both), critic(both)
    assert both.node_mask[1].sum() == 9 and both.candidates.shape[1] == 15
    torch.testing.assert_close(batched_a.logits[1, :3], alone_a.logits[0], atol=TOLERANCE, rtol=0)
    torch.testing.assert_close(batched_c.q1[1, :3], alone_c.q1[0], atol=TOLERANCE, rtol=0)
    torch.testing.assert_close(batched_c.q2[1, :3], alone_c.q2[0], atol=TOLERANCE, rtol=0)
    torch.testing.assert_close(batched_c.v[1], alone_c.v[0], atol=TOLERANCE, rtol=0)
    torch.testing.assert_close(batched_a.embeddings.graph[1], alone_a.embeddings.graph[0], atol=TOLERANCE, rtol=0)


def test_the_pointer_never_prefers_a_masked_candidate() -> None:
    rng = np.random.default_rng(2)
    actor, _ = models()
    for trial in range(6):
        graphs = [synthetic(rng, int(rng.integers(4, 30)), int(rng.integers(1, 12))) for _ in range(8)]
        batch = collate(graphs)
        counts = torch.as_tensor([len(g.candidate_nodes) for g in graphs])
        real = torch.arange(batch.candidates.shape[1])[None] < counts[:, None]
        for _ in range(5):
            mask = real & torch.as_tensor(rng.uniform(size=real.shape) < 0.4)
            mask[0] = False  # one graph with nothing reachable
            with torch.no_grad():
                logits = actor(batch._replace(candidate_mask=mask)).logits
            best = logits.argmax(-1)
            assert all(bool(mask[b, best[b]]) for b in range(8) if mask[b].any()), trial
            assert (logits[~mask] == MASKED_LOGIT).all() and (logits[mask] > -11).all()
            assert not torch.isnan(torch.log_softmax(logits, -1)).any()


def test_renumbering_the_nodes_leaves_the_outputs_unchanged() -> None:
    rng = np.random.default_rng(3)
    observation = synthetic(rng, 25, 7)
    order = rng.permutation(25)
    actor, critic = models()
    with torch.no_grad():
        original, shuffled = collate([observation]), collate([permuted(observation, order)])
        assert shuffled.robot[0] != 0 or order[0] == 0
        torch.testing.assert_close(actor(shuffled).logits, actor(original).logits, atol=TOLERANCE, rtol=0)
        judged, again = critic(original), critic(shuffled)
    torch.testing.assert_close(again.q1, judged.q1, atol=TOLERANCE, rtol=0)
    torch.testing.assert_close(again.v, judged.v, atol=TOLERANCE, rtol=0)


def test_without_injection_the_bev_does_not_matter_and_with_it_it_does() -> None:
    rng = np.random.default_rng(4)
    batch = collate([synthetic(rng, 20, 6), synthetic(rng, 12, 4)])
    other = batch._replace(bev=torch.rand_like(batch.bev) * 3)
    plain, _ = models(NetworkConfig(bev_injection=False))
    injected, critic = models()
    assert parameter_count(plain) < parameter_count(injected) - 100_000
    with torch.no_grad():
        out = plain(batch)
        assert torch.equal(out.embeddings.after, out.embeddings.before)
        assert torch.equal(plain(other).logits, out.logits)
        assert (injected(other).logits - injected(batch).logits)[batch.candidate_mask].abs().max() > 1e-4
        assert (critic(other).v - critic(batch).v).abs().max() > 1e-5
        assert not torch.equal(injected(batch).embeddings.after, injected(batch).embeddings.before)


def _grad_norm(parameter: torch.nn.Parameter) -> float:
    return 0.0 if parameter.grad is None else float(parameter.grad.norm())


def test_gradients_reach_every_branch() -> None:
    rng = np.random.default_rng(5)
    batch = collate([synthetic(rng, 18, 5), synthetic(rng, 30, 8)])
    actor, critic = models()
    for model in (actor.train(), critic.train()):
        out = model(batch)
        scores = out.logits if isinstance(model, Actor) else out.q1 + out.q2 + out.v[:, None]
        (torch.log_softmax(scores, -1)[batch.candidate_mask].sum() + scores[batch.candidate_mask].sum()).backward()
        encoder = model.encoder
        reached = {'gcn': encoder.gcn[0].weight, 'query': encoder.attention.query.weight,
                   'key': encoder.attention.key.weight, 'value': encoder.attention.value.weight,
                   'gate': encoder.gate.weight, 'unet': encoder.injection.unet.down[0][0].weight,
                   'bottleneck': encoder.injection.unet.attention.in_proj_weight,
                   'cross': encoder.injection.attention.in_proj_weight, 'types': encoder.type_embedding.weight}
        for name, parameter in reached.items():
            assert _grad_norm(parameter) > 0, name
        assert all(p.grad is None or torch.isfinite(p.grad).all() for p in model.parameters())


def test_unreachable_candidates_and_a_lone_robot_give_finite_outputs() -> None:
    rng = np.random.default_rng(6)
    lone = synthetic(rng, 1, 0)
    cut = synthetic(rng, 12, 3, cut=5)
    batch = collate([cut, lone])
    assert not batch.candidate_mask.any()
    actor, critic = models()
    acted, judged = actor.train()(batch), critic.train()(batch)
    assert (acted.logits == MASKED_LOGIT).all() and (judged.q1 == 0).all() and (judged.q2 == 0).all()
    assert all(torch.isfinite(t).all() for t in (judged.v, *acted.embeddings, *judged.embeddings))
    log_pi = torch.log_softmax(acted.logits, -1)
    assert torch.isfinite(log_pi).all()
    (log_pi.sum() + judged.v.sum()).backward()
    assert all(p.grad is None or torch.isfinite(p.grad).all() for p in (*actor.parameters(), *critic.parameters()))


def test_adjacency_normalisation_ignores_padding() -> None:
    adjacency = torch.zeros(1, 4, 4)
    adjacency[0, 0, 1] = adjacency[0, 1, 0] = adjacency[0, 1, 3] = adjacency[0, 3, 1] = 1.0
    mask = torch.tensor([[True, True, True, False]])
    normalised = normalised_adjacency(adjacency, mask)
    expected = torch.tensor([[0.5, 0.5, 0, 0], [0.5, 0.5, 0, 0], [0, 0, 1, 0], [0, 0, 0, 0.0]])
    torch.testing.assert_close(normalised[0], expected)


def test_the_edges_matter() -> None:
    rng = np.random.default_rng(9)
    observation = synthetic(rng, 20, 6)
    tree = observation._replace(edges=observation.edges[:19], lengths=observation.lengths[:19])
    assert len(observation.edges) > 19
    actor, _ = models()
    with torch.no_grad():
        full, sparse = collate([observation]), collate([tree])
        assert torch.equal(full.candidate_mask, sparse.candidate_mask)
        assert (actor(full).logits - actor(sparse).logits).abs().max() > 1e-4


def test_linear_attention_of_one_node_is_its_value_even_when_query_and_key_cancel() -> None:
    torch.manual_seed(0)
    attention = LinearGlobalAttention(8)
    with torch.no_grad():
        attention.query.weight.copy_(-attention.key.weight)
        attention.query.bias.copy_(-attention.key.bias)
    nodes = torch.randn(1, 3, 8)
    mask = torch.tensor([[True, False, False]])
    out = attention(nodes, mask)
    torch.testing.assert_close(out[0, 0], attention.value(nodes)[0, 0], atol=TOLERANCE, rtol=0)
    assert (out[0, 1:] == 0).all()


def test_the_same_seed_builds_the_same_network_and_bad_shapes_are_refused() -> None:
    rng = np.random.default_rng(7)
    batch = collate([synthetic(rng, 10, 3)])
    first, second = models()[0](batch).logits, models()[0](batch).logits
    assert torch.equal(first, second)
    assert 100_000 < parameter_count(Actor()) < 300_000 and 100_000 < parameter_count(Critic()) < 300_000
    with pytest.raises(ValueError, match='BEV'):
        GraphEncoder()(collate([synthetic(rng, 10, 3)], bev_size=2 * BEV_SIZE))
    with pytest.raises(ValueError, match='features'):
        Actor()(batch._replace(features=batch.features[..., :9]))


@pytest.mark.skipif(not torch.cuda.is_available(), reason='needs CUDA')
def test_the_network_runs_where_its_batch_is() -> None:
    rng = np.random.default_rng(8)
    batch = collate([synthetic(rng, 14, 4), synthetic(rng, 8, 2)])
    actor, critic = models()
    gpu_actor = Actor(device='cuda').eval()
    gpu_actor.load_state_dict(actor.state_dict())
    with torch.no_grad():
        on_cpu = actor(batch).logits
        logits = gpu_actor(batch.to('cuda')).logits
        values = Critic(device='cuda').eval()(collate([synthetic(rng, 5, 2)], device='cuda')).v
    assert logits.device.type == 'cuda' and values.device.type == 'cuda' and torch.isfinite(values).all()
    torch.testing.assert_close(logits.cpu(), on_cpu, atol=1e-3, rtol=0)
