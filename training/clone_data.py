"""Recording the reference controller's decisions on the PettingZoo env, for cloning (`training.imitation`).

Two levels per recorded robot-step: the controller's own action (wheels and LED scores, `Demonstrations.wheels`)
and its behaviour as a `policies.behaviour_wrapper.Primitive` (`Demonstrations.primitives`). The controller's four
behaviours map onto the five primitives by its state after the step's transitions (`primitive_labels`):

| controller                                 | primitive     |
|--------------------------------------------|---------------|
| search                                     | SEARCH        |
| explore, outward, prey not in view         | OUTWARD       |
| explore, outward, prey in view             | APPROACH_PREY |
| explore, homeward (left a chain)           | HOMEWARD      |
| chain                                      | HOLD          |
| finished                                   | HOLD          |

Not one-to-one: explore is split by its memory (outward or homeward) and by what it sees (an outward explorer's
motion is the prey approach while the prey is in view); chain and finished both become HOLD, whose motion is
chain spacing plus, at a tail that sees the prey, a lean towards it with `tail_prey_pull` (1.0 in the controller's
parameters), where finished approaches the prey at gain 1 while its previous neighbour is within reach and it is
farther than 0.26 m, plus the same spacing: near, not equal. The primitives also choose their followed colour by
their own rule (HOLD takes the nearest chain colour when it starts, the controller keeps the one it followed).

`record` runs episodes with either driver:
- the controller (behaviour cloning): its own actions drive the env;
- a learner (DAgger): the learner's primitives drive the env through a `BehaviourExecutor`, and a shadow controller
  labels every step. Before each step the shadow is put in the state the learner's previous primitive stands for
  (`sync_controller`), with the colour the executor follows, so that its label is what the controller would decide
  from where the learner actually is -- the correction DAgger needs, not the controller's own diverging plan;
- a wheels-level learner (DAgger at the wheels level): its actions drive the env and the controller labels from
  its own memory, which its transitions keep from what it sees; there is no primitive to sync it to.

Each row also keeps the robot's `policies.chain_flags.hold_memory` state as a policy driving those choices would
hold it (`Demonstrations.hold_state`), for a model whose input ends with the chain flags.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

import chainenv
from chainenv.layout import BLOB_VALID, Led
from policies.behaviour_wrapper import Primitive
from policies.atomic import atomic_path
from policies.chain_flags import FINISHED_HOLD, NOT_HOLDING, hold_memory, prey_in_reach
from policies.controller import CHAIN, EXPLORE, FINISHED, SEARCH, ChainController
from policies.learned import LearnedPolicy
from policies.paper_pair import PAPER_PAIR
from policies.protocol import default_policy_seed, steps_for

def primitive_labels(behaviour: np.ndarray, homeward: np.ndarray, sees_prey: np.ndarray) -> np.ndarray:
    """(n,) the `Primitive` standing for each robot's controller state (the table in the module docstring)."""
    labels = np.full(len(behaviour), Primitive.HOLD, dtype=np.int64)
    explore = behaviour == EXPLORE
    labels[explore & ~homeward] = np.where(sees_prey, Primitive.APPROACH_PREY, Primitive.OUTWARD)[explore & ~homeward]
    labels[explore & homeward] = Primitive.HOMEWARD
    labels[behaviour == SEARCH] = Primitive.SEARCH
    return labels


def sync_controller(controller: ChainController, previous: np.ndarray, follow: np.ndarray,
                    hold_state: np.ndarray | None = None) -> None:
    """Put the controller in the state that each robot's previous primitive stands for (DAgger's labeller), with
    `follow` (the executor's colours; 0 = none yet, which keeps the controller's). A HOLD robot that the controller
    has as finished stays finished, unless `hold_state` (the learner's `hold_memory`, for a model that reads the
    chain flags) says which HOLDs are finished and which are chain members; -1 (no previous primitive) changes
    nothing."""
    searching = previous == Primitive.SEARCH
    exploring = np.isin(previous, (Primitive.OUTWARD, Primitive.APPROACH_PREY, Primitive.HOMEWARD))
    holding = (previous == Primitive.HOLD) & ~np.isin(controller.behaviour, (CHAIN, FINISHED))
    controller.behaviour[searching] = SEARCH
    controller.behaviour[exploring] = EXPLORE
    controller.behaviour[holding] = CHAIN
    if hold_state is not None:
        held = previous == Primitive.HOLD
        controller.behaviour[held] = np.where(hold_state[held] == FINISHED_HOLD, FINISHED, CHAIN)
    controller.homeward[exploring] = previous[exploring] == Primitive.HOMEWARD
    known = (previous >= 0) & (follow != Led.OFF)
    controller.follow[known] = follow[known]


@dataclass
class Demonstrations:
    """Recorded robot-steps, one row each, episodes one after the other (robots interleaved within a step)."""

    observations: np.ndarray  # (m, layout.size) float32
    previous: np.ndarray  # (m,) int64: the primitive the robot executed the step before; -1 at an episode's start
    primitives: np.ndarray  # (m,) int64: the controller's label (`primitive_labels`)
    hold_state: np.ndarray  # (m,) int8: the robot's `chain_flags.hold_memory` state before the row's decision
    wheels: np.ndarray  # (m, 6) float32: the controller's own action (wheel speeds, LED scores)
    episode: np.ndarray  # (m,) int64: index of the recorded episode, for splits that keep episodes apart

    def __len__(self) -> int:
        return len(self.primitives)

    def subset(self, rows: np.ndarray) -> Demonstrations:
        return Demonstrations(**{f.name: getattr(self, f.name)[rows] for f in fields(self)})

    @classmethod
    def concatenate(cls, parts: list[Demonstrations]) -> Demonstrations:
        """Parts one after the other, each part's episodes renumbered after the previous parts'."""
        if not parts:
            raise ValueError("parts is empty: nothing to concatenate")
        offsets = np.cumsum([0] + [int(p.episode.max()) + 1 if len(p) else 0 for p in parts[:-1]])
        joined = {f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(cls)}
        joined["episode"] = np.concatenate([p.episode + o for p, o in zip(parts, offsets)])
        return cls(**joined)

    def save(self, path: str | Path) -> None:
        """One compressed .npz, written atomically."""
        with atomic_path(Path(path)) as temporary, open(temporary, "wb") as file:
            np.savez_compressed(file, **{f.name: getattr(self, f.name) for f in fields(self)})

    @classmethod
    def load(cls, path: str | Path) -> Demonstrations:
        with np.load(path) as data:
            return cls(**{f.name: data[f.name] for f in fields(cls)})


def record(n_robots: int, distance: float, seeds: list[int], time_limit: float, learner: LearnedPolicy | None = None,
           pair: tuple[float, float] = PAPER_PAIR) -> Demonstrations:
    """Episodes at (n_robots, distance), one per env seed, each until success or `time_limit` seconds; the
    controller (P(e->c), P(c->e)) = `pair`, seeded as evaluation's trials seed it. Without `learner` the controller
    drives; with one, the learner drives and the controller labels, synced to a behaviours-level learner's
    primitives (module docstring)."""
    if not seeds:
        raise ValueError("seeds is empty: give at least one env seed")
    if not isinstance(time_limit, (int, float)) or time_limit <= 0:
        raise ValueError(f"time_limit = {time_limit!r} must be a positive number of seconds")
    return Demonstrations.concatenate([_episode(n_robots, distance, seed, time_limit, learner, pair)
                                       for seed in seeds])


def _episode(n_robots: int, distance: float, seed: int, time_limit: float, learner: LearnedPolicy | None,
             pair: tuple[float, float]) -> Demonstrations:
    env = chainenv.parallel_env(n_robots=n_robots, prey_distance=distance)
    observations, _ = env.reset(seed=seed)
    agents = env.possible_agents
    policy_seed = default_policy_seed(seed)
    controller = ChainController(*pair, layout=env.layout)
    controller.reset(agents, seed=policy_seed)
    if learner is not None:
        learner.reset(agents, seed=policy_seed)
    syncs = learner is not None and learner.card.action_level == "behaviours"
    previous = np.full(len(agents), -1, dtype=np.int64)
    hold_state = np.full(len(agents), NOT_HOLDING, dtype=np.int8)  # as a policy making the `previous` choices keeps it
    reads_flags = learner is not None and learner.card.chain_flags
    prey_seen = env.layout.blobs("red").start + BLOB_VALID  # the nearest red blob's valid flag
    rows: dict[str, list[np.ndarray]] = {"observations": [], "previous": [], "primitives": [], "hold_state": [],
                                         "wheels": []}
    for _ in range(steps_for(time_limit, env.config.control_dt)):
        obs = np.stack([observations[a] for a in agents])
        if syncs:
            sync_controller(controller, previous, learner.followed, hold_state if reads_flags else None)
        own = controller.act(observations)
        wheels = np.stack([own[a] for a in agents])
        labels = primitive_labels(controller.behaviour, controller.homeward, obs[:, prey_seen] > 0.5)
        for name, value in (("observations", obs), ("previous", previous), ("primitives", labels),
                            ("hold_state", hold_state), ("wheels", wheels)):
            rows[name].append(value)
        if learner is None:
            actions, previous = own, labels
        else:
            actions = learner.act(observations)
            previous = np.asarray(learner.choices, dtype=np.int64).copy() if syncs else labels
        hold_state = hold_memory(hold_state, previous, prey_in_reach(obs, env.layout))
        observations, _, terminations, truncations, _ = env.step(actions)
        if any(terminations.values()) or any(truncations.values()):
            break
    env.close()
    stacked = {name: np.concatenate(values) for name, values in rows.items()}
    return Demonstrations(**stacked, episode=np.zeros(len(stacked["primitives"]), dtype=np.int64))
