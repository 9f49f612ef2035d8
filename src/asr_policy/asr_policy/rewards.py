"""The paper's reward, eq. (1): R(s, a, s') = -lambda R_c(s, s') + R_f(s')."""

from __future__ import annotations

from typing import NamedTuple

TERMINAL_BONUS = 100.0  # R_f
TRAVEL_COST_WEIGHT = 1.0  # lambda


class Reward(NamedTuple):
    """The terms a decision record carries."""

    travel_cost: float  # R_c: metres travelled to the chosen viewpoint
    terminal_bonus: float  # R_f when the next graph offers no reachable viewpoint, else 0
    travel_cost_weight: float
    reward: float
    terminal: bool


def reward(*, travel_cost: float, complete: bool, terminal_bonus: float = TERMINAL_BONUS,
           travel_cost_weight: float = TRAVEL_COST_WEIGHT) -> Reward:
    """The reward of one transition; ``complete``: the graph after it has no reachable viewpoint."""
    bonus = terminal_bonus if complete else 0.0
    return Reward(travel_cost, bonus, travel_cost_weight, -travel_cost_weight * travel_cost + bonus, complete)
