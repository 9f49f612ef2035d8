"""The offline-RL dataset on the committed sample episode bag and on bags rewritten from it."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import StoragePlugin

from asr_policy.dataset_cli import main
from asr_policy.decision import bev_array
from asr_policy.learned.batch import BEV_SIZE, bev_tensor
from asr_policy.learned.dataset import (
    DatasetError,
    TransitionSet,
    build_dataset,
    describe_sources,
    format_stats,
    transitions_from_bag,
)
from asr_policy.learned.dataset_file import load_dataset, save_dataset

SAMPLE = Path(__file__).resolve().parents[3] / 'bags' / 'sample_episode'
TOPICS = ('/graph', '/bev', '/decision_record')
OBSERVATION_FIELDS = ('positions', 'features', 'edges', 'lengths', 'candidate_nodes', 'exploration', 'exploitation',
                      'types')

# (topic, message, log time) -> (message, log time), or None to leave the message out
Change = Callable[[str, object, int], tuple[object, int] | None]


def rewrite(source: Path, target: Path, change: Change = lambda topic, msg, stamp: (msg, stamp)) -> Path:
    """A new bag of the source's /graph, /bev and /decision_record messages, each passed through ``change``."""
    with AnyReader([source]) as reader, Writer(target, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        wanted = [c for c in reader.connections if c.topic in TOPICS]
        out = {c.topic: writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest)
               for c in wanted}
        for connection, stamp, raw in reader.messages(connections=wanted):
            changed = change(connection.topic, reader.deserialize(raw, connection.msgtype), stamp)
            if changed is not None:
                msg, stamp = changed
                writer.write(out[connection.topic], stamp, reader.typestore.serialize_cdr(msg, connection.msgtype))
    return target


@pytest.fixture(scope='module')
def recorded() -> dict[str, dict[int, object]]:
    """The sample's graphs, BEVs and decision records by step id, read with rosbags alone."""
    out: dict[str, dict[int, object]] = {topic: {} for topic in TOPICS}
    with AnyReader([SAMPLE]) as reader:
        for connection, _, raw in reader.messages(connections=[c for c in reader.connections if c.topic in TOPICS]):
            msg = reader.deserialize(raw, connection.msgtype)
            out[connection.topic][int(msg.step_id)] = msg
    return out


@pytest.fixture(scope='module')
def sample_set() -> TransitionSet:
    return build_dataset([SAMPLE], progress=False)


@pytest.fixture(scope='module')
def small_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The sample's three dataset topics alone: a quicker source to rewrite than the whole bag."""
    return rewrite(SAMPLE, tmp_path_factory.mktemp('bags') / 'small')


def assert_same_observation(a, b) -> None:
    for field in OBSERVATION_FIELDS:
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    assert a.robot_node == b.robot_node


def test_each_decision_with_a_next_graph_is_a_transition(sample_set, recorded) -> None:
    graphs, records = recorded['/graph'], recorded['/decision_record']
    kept = sorted(s for s, r in records.items() if r.chosen_candidate >= 0 and (r.terminal or max(graphs) > s))
    assert 0 < len(kept) < len(records)  # the budget cut the sample: its last decision has no next graph
    assert [t.step for t in sample_set] == kept
    assert sample_set.stats.dropped == len(records) - len(kept)
    assert sample_set.stats.episodes == 1 and sample_set.stats.graph_kind == 'skeleton3d'
    for t in sample_set:
        record = records[t.step]
        assert t.action == record.chosen_candidate and 0 <= t.action < len(t.state.candidate_nodes)
        assert (t.reward, t.travel_cost, t.terminal) == (record.reward, record.travel_cost, record.terminal)
        np.testing.assert_array_equal(t.state.features, np.reshape(graphs[t.step].node_features, (-1, 10)))
        following = min(s for s in graphs if s > t.step)
        np.testing.assert_array_equal(t.next_state.features, np.reshape(graphs[following].node_features, (-1, 10)))
    transitions = list(sample_set)
    for before, after in zip(transitions, transitions[1:]):
        assert_same_observation(before.next_state, after.state)
    assert sample_set.stats.returns[0] == pytest.approx(sum(t.reward for t in transitions))


def test_states_carry_the_bev_of_their_own_step(sample_set, recorded) -> None:
    for t in sample_set:
        expected = bev_tensor(bev_array(recorded['/bev'][t.step]).copy()).numpy()
        assert t.state.bev.shape == (10, BEV_SIZE, BEV_SIZE)
        np.testing.assert_allclose(t.state.bev.astype(np.float32), expected, rtol=2e-3, atol=1e-3)
    assert not np.array_equal(sample_set[0].state.bev, sample_set[1].state.bev)


def test_pairing_goes_by_step_id_not_by_message_order(small_bag, sample_set, tmp_path) -> None:
    def records_and_bevs_first(topic: str, msg, stamp: int):  # newest step first, before every graph
        return (msg, stamp) if topic == '/graph' else (msg, 1_000_000 - int(msg.step_id))
    shuffled = transitions_from_bag(rewrite(small_bag, tmp_path / 'shuffled', records_and_bevs_first))
    assert len(shuffled) == len(sample_set)
    for a, b in zip(shuffled, sample_set):
        assert (a.step, a.action, a.reward) == (b.step, b.action, b.reward)
        assert_same_observation(a.state, b.state)
        assert_same_observation(a.next_state, b.next_state)
        np.testing.assert_array_equal(a.state.bev, b.state.bev)


def test_save_and_load_keep_every_transition(sample_set, recorded, tmp_path) -> None:
    path = tmp_path / 'data' / 'dataset.npz'
    save_dataset(sample_set, path)
    loaded = load_dataset(path)
    assert len(loaded) == len(sample_set) and loaded.graph_kind == sample_set.graph_kind
    for a, b in zip(loaded, sample_set):
        assert (a.action, a.reward, a.travel_cost, a.terminal, a.episode, a.step) == \
            (b.action, b.reward, b.travel_cost, b.terminal, b.episode, b.step)
        assert_same_observation(a.state, b.state)
        assert (a.next_state is None) == (b.next_state is None)
        if b.next_state is not None:
            assert_same_observation(a.next_state, b.next_state)
        raw = bev_tensor(bev_array(recorded['/bev'][a.step]).copy()).numpy()
        np.testing.assert_allclose(a.state.bev.astype(np.float32), raw, rtol=2e-3, atol=1e-3)
    assert loaded.stats.dropped == sample_set.stats.dropped
    np.testing.assert_allclose(loaded.stats.returns, sample_set.stats.returns)
    np.testing.assert_allclose(loaded.stats.path_lengths, sample_set.stats.path_lengths)
    assert path.stat().st_size / len(loaded) < 10 * BEV_SIZE * BEV_SIZE * 2  # below one raw float16 BEV each
    assert loaded.sources == sample_set.sources == {'sample_episode': 'two_room:0'}  # from the bag's episode status


def test_each_episode_keeps_its_source_and_the_summary_names_the_scenes(small_bag, sample_set) -> None:
    assert sample_set.stats.sources == ('two_room:0',) and 'scenes: two_room seeds 0' in format_stats(sample_set.stats)
    without_status = build_dataset([small_bag], progress=False)  # the three dataset topics alone
    assert without_status.sources == {'small': ''} and 'scenes: unknown 1' in format_stats(without_status.stats)
    assert describe_sources(['two_room:3', 'two_room:0', 'two_room:1', 'apartment:1000000', 'two_room:2']) == \
        'two_room seeds 0-3; apartment seeds 1000000'
    assert describe_sources([]) == 'none'


def test_sample_scales_rewards_and_marks_terminal_transitions(sample_set) -> None:
    batch = sample_set.sample(16, rng=np.random.default_rng(3), reward_scale=50.0)
    assert batch.actions.shape == batch.rewards.shape == batch.dones.shape == (16,)
    assert batch.states.features.shape[0] == batch.next_states.features.shape[0] == 16
    assert batch.states.bev.shape == (16, 10, BEV_SIZE, BEV_SIZE) and batch.dones.sum() == 0
    by_outcome: dict[tuple[int, float], list] = {}
    for t in sample_set:  # the transitions a drawn action and scaled reward can be
        by_outcome.setdefault((t.action, round(t.reward, 4)), []).append(t)
    for b, (action, scaled) in enumerate(zip(batch.actions.tolist(), batch.rewards.tolist())):
        nodes = int(batch.next_states.node_mask[b].sum())
        assert any(len(t.next_state.positions) == nodes and np.allclose(
            batch.next_states.features[b, :nodes].numpy(), t.next_state.features, atol=1e-6)
            for t in by_outcome[(action, round(scaled * 50.0, 4))])
    assert batch.states.candidate_mask[np.arange(16), batch.actions].all()  # the expert chose reachable candidates
    first = sample_set[0]
    terminal = first._replace(terminal=True, next_state=None, reward=100.0 - first.travel_cost)
    mixed = TransitionSet([terminal, sample_set[1]], graph_kind='skeleton3d')
    batch = mixed.sample(32, rng=np.random.default_rng(0))
    ends = np.isclose(batch.rewards.numpy(), terminal.reward / 100.0)
    assert 0 < int(ends.sum()) < 32 and batch.dones.tolist() == ends.astype(float).tolist()
    nodes = len(first.state.positions)
    for b in np.flatnonzero(ends):  # a terminal transition's next state is its state, as a placeholder
        np.testing.assert_array_equal(batch.next_states.features[b, :nodes], batch.states.features[b, :nodes])
    assert mixed.stats.terminal_episodes == 1


def test_split_keeps_episodes_whole(small_bag, tmp_path) -> None:
    folder = tmp_path / 'bags'
    for name in ('episode_a', 'episode_b', 'episode_c'):
        rewrite(small_bag, folder / name)
    (folder / 'episodes.json').write_text('[]\n')  # what asr_collect writes beside the bags
    dataset = build_dataset([folder], progress=False)
    assert dataset.stats.episodes == 3 and dataset.stats.dropped == 3
    train, validation = dataset.split(validation=0.34, rng=np.random.default_rng(1))
    assert len(train.episodes) == 2 and len(validation.episodes) == 1
    assert not set(train.episodes) & set(validation.episodes)
    assert len(train) + len(validation) == len(dataset)
    assert train.stats.dropped + validation.stats.dropped == dataset.stats.dropped
    summary = format_stats(dataset.stats)
    assert 'from 3 episode(s)' in summary and 'decisions left out: 3 (last decisions without a next graph' in summary


def _drop_graph(step: int) -> Change:
    return lambda topic, msg, stamp: None if topic == '/graph' and msg.step_id == step else (msg, stamp)


def _edit(topic: str, step: int, **fields) -> Change:
    def change(name: str, msg, stamp: int):
        if name == topic and msg.step_id == step:
            for field, value in fields.items():
                setattr(msg, field, value)
        return msg, stamp
    return change


@pytest.mark.parametrize(('change', 'reason'), [
    (lambda topic, msg, stamp: None if topic == '/decision_record' else (msg, stamp), 'no /decision_record'),
    (lambda topic, msg, stamp: None if topic == '/graph' else (msg, stamp), 'no /graph'),
    (_drop_graph(4), 'record of step 4 in'),
    (_edit('/decision_record', 3, chosen_candidate=999), 'chose candidate 999'),
    (_edit('/graph', 3, step_id=1), 'do not increase'),
], ids=['no records', 'no graphs', 'record without graph', 'candidate out of range', 'steps not increasing'])
def test_a_damaged_bag_is_refused_by_name(small_bag, tmp_path, change: Change, reason: str) -> None:
    bag = rewrite(small_bag, tmp_path / 'damaged', change)
    with pytest.raises(DatasetError, match=reason) as error:
        build_dataset([bag], progress=False)
    assert str(bag) in str(error.value)


def test_bags_of_different_graph_kinds_are_refused(small_bag, tmp_path) -> None:
    def voronoi(topic: str, msg, stamp: int):
        if topic == '/graph':
            msg.graph_kind = 'voronoi2d'
        return msg, stamp
    other = rewrite(small_bag, tmp_path / 'voronoi', voronoi)
    assert transitions_from_bag(other)  # alone, it is a good bag
    with pytest.raises(DatasetError, match='one graph kind') as error:
        build_dataset([small_bag, other], progress=False)
    assert str(other) in str(error.value)


def test_missing_or_bagless_paths_and_no_paths_are_refused(tmp_path) -> None:
    with pytest.raises(DatasetError, match='No episode bags given'):
        build_dataset([], progress=False)
    with pytest.raises(DatasetError, match='does not exist') as error:
        build_dataset([tmp_path / 'nowhere'], progress=False)
    assert str(tmp_path / 'nowhere') in str(error.value)
    (tmp_path / 'empty').mkdir()
    with pytest.raises(DatasetError, match='holds none'):
        build_dataset([tmp_path / 'empty'], progress=False)


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _future_version(path: Path) -> None:
    with np.load(path) as archive:
        arrays = {name: archive[name] for name in archive.files}
    with open(path, 'wb') as file:
        np.savez(file, **{**arrays, 'format_version': np.array(99)})


def _drop_candidates(path: Path) -> None:
    with np.load(path) as archive:
        arrays = {name: archive[name] for name in archive.files if name != 'candidate_nodes'}
    with open(path, 'wb') as file:
        np.savez(file, **arrays)


@pytest.mark.parametrize(('damage', 'reason'), [
    (lambda path: path.unlink(), 'does not exist'),
    (lambda path: path.write_bytes(b''), 'is empty'),
    (_truncate, 'truncated or corrupt'),
    (_future_version, 'format version 99'),
    (_drop_candidates, 'corrupt'),
], ids=['missing', 'empty', 'truncated', 'unknown version', 'array missing'])
def test_a_damaged_dataset_file_is_refused_by_name(sample_set, tmp_path, damage, reason: str) -> None:
    path = tmp_path / 'dataset.npz'
    save_dataset(sample_set, path)
    damage(path)
    with pytest.raises(DatasetError, match=reason) as error:
        load_dataset(path)
    assert str(path) in str(error.value)


def test_the_command_writes_a_loadable_dataset_and_refuses_a_missing_path(sample_set, tmp_path, capsys) -> None:
    output = tmp_path / 'dataset.npz'
    assert main([str(tmp_path / 'nowhere'), '--output', str(output), '--no-progress']) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith('asr_dataset: ') and str(tmp_path / 'nowhere') in error and '\n' not in error
    assert not output.exists()
    assert main([str(SAMPLE), '--output', str(output), '--no-progress']) == 0
    assert 'per transition' in capsys.readouterr().out
    assert len(load_dataset(output)) == len(sample_set)
