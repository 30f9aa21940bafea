"""Why trials fail: every path that formed and broke, classified from the world and the policy-reported behaviours.

`BreakRecorder` watches a trial step by step (`run_trial(..., observer=...)`). When a path that existed at step t-1
is gone at step t, the break is put in the first class that fits, in this order:

- `tail left`: the path's last robot went from chain to explore (P(c->e) at the tail, paper 4);
- `finished lost`: the last robot was finished and went back to search (it lost its previous neighbour);
- `member left`: another robot of the path stopped being a chain member (lost its previous neighbour, or folded);
- `led changed`: a robot of the path shows another colour while its behaviour is unchanged (it took another
  previous neighbour);
- `gap edge`: the same robots still form a chain, but the last one is now farther than `path_prey_gap` from the prey;
- `link stretched`: two consecutive robots of the path no longer see each other (or the first no longer sees the
  nest), with LEDs and behaviours unchanged;
- `other`.

Each break also records how long the path had held, whether a path was back within 1 s, and how many robots not on
the path were within `CROWD_RADIUS` of the prey (a crowd pushing at the chain's end). For every trial it records the
longest chain's reach and the number of competing nest-rooted chains. Nothing here reaches into the policy: it reads
`env.world_state`, `env.chain_analysis` and the policy's optional `behaviours` attribute, as every measure does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

import chainenv
from chainenv.path import chain_links
from evaluation.policies import Policy
from evaluation.trial import BEHAVIOURS

BREAK_CLASSES = ("tail left", "finished lost", "member left", "led changed", "gap edge", "link stretched", "other")
EXPLORE_BEHAVIOUR, CHAIN_BEHAVIOUR, FINISHED_BEHAVIOUR = (BEHAVIOURS.index(b) for b in ("explore", "chain", "finished"))
CROWD_RADIUS = 0.45  # metres from the prey centre: within reach of a robot at the path's end (0.46 m)


@dataclass
class PathBreak:
    """One path that formed and broke before success."""

    time: float  # seconds, the first step without the path
    cause: str  # one of BREAK_CLASSES
    held: float  # seconds the path had existed
    robots: int  # robots on the path just before the break
    crowd: int  # robots not on the path within CROWD_RADIUS of the prey
    tail_behaviour: int  # the last robot's policy-reported behaviour before the break (-1: not reported)
    restored_after: float = math.inf  # seconds until some path existed again (inf: never, in this trial)


@dataclass
class TrialFailures:
    """What one trial shows about its paths and chains."""

    breaks: list[PathBreak] = field(default_factory=list)
    path_steps: int = 0
    steps: int = 0
    max_reach: float = 0.0  # metres, longest nest-rooted chain at any step
    max_chain_robots: int = 0
    chain_count_sum: int = 0  # sum over steps of the nest-rooted chains
    multi_chain_steps: int = 0  # steps with two or more nest-rooted chains

    @property
    def mean_chains(self) -> float:
        return self.chain_count_sum / self.steps if self.steps else 0.0

    @property
    def multi_chain_share(self) -> float:
        return self.multi_chain_steps / self.steps if self.steps else 0.0


class BreakRecorder:
    """An observer for `run_trial`: classifies every path break and keeps the chain statistics of one trial."""

    def __init__(self) -> None:
        self.result = TrialFailures()
        self._previous: tuple[chainenv.WorldState, tuple[int, ...], np.ndarray | None, float] | None = None
        self._open: list[PathBreak] = []  # breaks not yet followed by a new path

    def __call__(self, env: chainenv.ChainEnv, policy: Policy) -> None:
        state, analysis = env.world_state, env.chain_analysis
        behaviours = getattr(policy, "behaviours", None)
        behaviours = None if behaviours is None else np.array(behaviours, dtype=np.int64)
        r = self.result
        r.steps += 1
        r.chain_count_sum += analysis.n_chains
        r.multi_chain_steps += analysis.n_chains >= 2
        if analysis.longest_chain_reach > r.max_reach:
            r.max_reach = float(analysis.longest_chain_reach)
        r.max_chain_robots = max(r.max_chain_robots, len(analysis.longest_chain))
        if analysis.has_path:
            r.path_steps += 1
            for gap in self._open:
                gap.restored_after = state.time - gap.time
            self._open = []
        previous = self._previous
        if previous is not None and previous[1] and not analysis.has_path:
            before, path, behaviours_before, since = previous
            cause = classify_break(before, state, path, behaviours_before, behaviours)
            crowd = _crowd(before, path)
            tail = -1 if behaviours_before is None else int(behaviours_before[path[-1]])
            gap = PathBreak(time=state.time, cause=cause, held=before.time - since, robots=len(path), crowd=crowd,
                            tail_behaviour=tail)
            r.breaks.append(gap)
            self._open.append(gap)
        since = (previous[3] if previous is not None and previous[1] else state.time)
        self._previous = (state, analysis.path or (), behaviours, since)


def classify_break(before: chainenv.WorldState, after: chainenv.WorldState, path: tuple[int, ...],
                   behaviours_before: np.ndarray | None, behaviours_after: np.ndarray | None) -> str:
    """The class of the break of `path` (a path in `before`, none in `after`), by the rules of the module doc."""
    tail = path[-1]
    if behaviours_before is not None and behaviours_after is not None:
        if behaviours_before[tail] == CHAIN_BEHAVIOUR and behaviours_after[tail] == EXPLORE_BEHAVIOUR:
            return "tail left"
        if behaviours_before[tail] == FINISHED_BEHAVIOUR and behaviours_after[tail] != FINISHED_BEHAVIOUR:
            return "finished lost"
        if np.any(behaviours_after[list(path)] != behaviours_before[list(path)]):
            return "member left"
    if np.any(after.leds[list(path)] != before.leds[list(path)]):
        return "led changed"
    if _is_chain(after, path):
        return "gap edge"
    return "link stretched"


def _is_chain(state: chainenv.WorldState, path: tuple[int, ...]) -> bool:
    """The robots of `path`, in order, still form a nest-rooted chain in `state` (not necessarily reaching the prey)."""
    first = path[0]
    if state.leds[first] != chainenv.Led.GREEN:
        return False
    if math.hypot(*(state.positions[first] - state.nest)) > state.range_of("blue")[first]:
        return False
    links = chain_links(state)
    return all(links[a, b] for a, b in zip(path, path[1:]))


def _crowd(state: chainenv.WorldState, path: tuple[int, ...]) -> int:
    if state.prey is None:
        return 0
    near = np.hypot(*(state.positions - state.prey).T) <= CROWD_RADIUS
    near[list(path)] = False
    return int(np.count_nonzero(near))
