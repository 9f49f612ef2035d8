"""The camera poses a wheeled robot can take, one configuration for its simulator, its candidates and its paths.

A ground robot's camera rides at a fixed height above the floor under it, pitches within a
range (a fixed mount: one pitch) and never rolls; the floor may rise or fall by at most a
step's height between two steps (stairs). The simulated bridge moves the camera so, the
skeleton samples candidate viewpoints and links them so, and a real robot sets the values
from its own mount. Both nodes declare these parameters from this one table, so that one
parameter file sets them for both.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from asr_common.errors import ConfigError
from asr_common.node_params import Param


class GroundReach(NamedTuple):
    """Camera height above the floor, pitch range (radians, positive down) and the step height."""

    camera_height: float = 1.2
    pitch_min: float = -0.6
    pitch_max: float = 0.6
    max_climb: float = 0.35

    def describe(self) -> str:
        """One line for a node's start-up log."""
        return (f'camera {self.camera_height} m above the floor, pitch {self.pitch_min}..{self.pitch_max} rad, '
                f'steps up to {self.max_climb} m')

    def clamp_pitch(self, pitch: float) -> float:
        """The nearest pitch the camera can take."""
        return min(max(pitch, self.pitch_min), self.pitch_max)


_DEFAULT = GroundReach()
PARAMS = {
    'camera_height': Param(_DEFAULT.camera_height, "ground robot: the camera's height above the floor under the "
                                                   "robot, metres (a real robot: its mount's z)"),
    'pitch_min': Param(_DEFAULT.pitch_min, 'ground robot: the highest the camera looks, radians below the horizon '
                                           '(negative: up; a fixed mount: its own pitch, as pitch_max)'),
    'pitch_max': Param(_DEFAULT.pitch_max, 'ground robot: the lowest the camera looks, radians below the horizon'),
    'max_climb': Param(_DEFAULT.max_climb, 'ground robot: the most the floor may rise or fall between two steps, '
                                           'metres (stairs)'),
}


def ground_reach(p: dict[str, Any]) -> GroundReach:
    """The reach from a node's parameter values; ConfigError for an empty pitch range or a non-positive height."""
    reach = GroundReach(camera_height=p['camera_height'], pitch_min=p['pitch_min'], pitch_max=p['pitch_max'],
                        max_climb=p['max_climb'])
    if reach.camera_height <= 0 or reach.max_climb < 0:
        raise ConfigError('camera_height must be positive and max_climb 0 or more.')
    if reach.pitch_min > reach.pitch_max:
        raise ConfigError(f'pitch_min {reach.pitch_min} is above pitch_max {reach.pitch_max}.')
    return reach
