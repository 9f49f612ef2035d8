"""Shared by the closed-loop tests: the reduced CPU setting, the loop commands' tiny runs, reading an episode bag."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader

# The loop tests' episodes: the reduced profile (64x64 frames, one Adam step per frame, 16x16 scoring) on
# two_room, as launch arguments (NAME:=VALUE) and overrides (NODE:NAME:=VALUE), the headless runner's words.
SMALL = ['profile:=reduced', 'sim_bridge:scene:=two_room']

# A node graph on a loaded 2-core machine can wait long for its map or its scores: the
# skeleton's timeouts are for dead services, not slow ones.
PATIENT = ['skeleton:map_timeout:=600.0', 'skeleton:scoring_timeout:=600.0',
           'policy:graph_timeout:=1500.0']  # and the policy asks again only after both


def read_bag(bag: Path) -> dict[str, list]:
    """Every message of a bag by topic, deserialised."""
    topics: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages():
            topics.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    return topics


def positions(topics: dict[str, list]) -> np.ndarray:
    """The camera positions of an episode bag, one per frame."""
    return np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in topics['/camera_pose']])


def is_override(word: str) -> bool:
    """``NODE:NAME:=VALUE`` (an override), not ``NAME:=VALUE`` (a launch argument)."""
    return ':' in word.partition(':=')[0]


def launch_argv(launch: str, *words: str) -> list[str]:
    """asr_launch of an asr_bringup launch file with ``words``: the arguments first, each override after --param."""
    return ['asr_launch', 'asr_bringup', launch, *(w for w in words if not is_override(w)),
            *(w for o in words if is_override(o) for w in ('--param', o))]


def half_argv(launch: str, words: list[str], *, nodes: tuple[str, ...]) -> list[str]:
    """One half of a node set split across hosts: every launch argument, and the overrides of ``nodes``."""
    return launch_argv(launch, *(w for w in words if not is_override(w) or w.split(':')[0] in nodes))


def command_words(*words: str) -> list[str]:
    """``words`` as the options of asr_headless, asr_collect and asr_evaluate: --profile, --mode and --param."""
    options = {'profile': '--profile', 'mode': '--mode'}
    return [w for word in words for w in ((options[word.partition(':=')[0]], word.partition(':=')[2])
                                           if not is_override(word) else ('--param', word))]


# The loop commands' tiny episodes: two_room at 32x32, 6 frames (test_loop_commands, test_scale_out).
TINY = ['--profile', 'reduced', *(w for o in ('sim_bridge:scene:=two_room', 'sim_bridge:width:=32',
                                              'sim_bridge:height:=32') for w in ('--param', o))]
COLLECTION = ['asr_collect', '--episodes', '2', '--scene', 'two_room', '--budget', '6', *TINY]
EVALUATION = ['asr_evaluate', '--methods', 'activegs', 'random', '--scene', 'two_room', '--family', 'validation',
              '--scenes', '1', '--seeds', '2', '--budget', '6', '--views', '2', *TINY]


def run(*argv: str, timeout: int = 600) -> subprocess.CompletedProcess:
    """A command to its end, its output captured."""
    return subprocess.run(list(argv), capture_output=True, text=True, timeout=timeout, check=False)


def run_into(folder: Path, *argv: str) -> Path:
    """Run a command that writes into ``folder`` (its ``--output``); ``folder``, once it has succeeded."""
    result = run(*argv, '--output', str(folder))
    assert result.returncode == 0, result.stderr[-2000:]
    return folder
