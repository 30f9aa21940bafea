"""The paper's hand-coded controller (section 4, Fig. 3 and 4) as a vectorised policy over all robots of an env.

Four behaviours -- search, explore, chain, finished -- each a sum of motor schemas (`policies.schemas`) plus
collision avoidance, switched by the transitions of Fig. 4. The controller reads only observations and its own
memory (behaviour, the colour it follows, outward or homeward, turn timers); it never touches the world.
SPEC 5 and docs/model.md list the points the paper leaves open and what was chosen for each.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from chainenv.layout import ACTION_LAYOUT, Led, ObservationLayout, make_actions, next_led
from policies.paper_pair import PAPER_PAIR
from policies.perception import RED, Perception
from policies import controller_kernels, schemas
from policies.params import ControllerParams, controller_params

PREY_FINISH_DISTANCE = 0.30  # explore -> finished when the prey is seen closer than this (paper 4)
FINISHED_HOLD = 0.26  # a finished robot closes in on the prey until its centre is this near
REACHED = 0.35  # an explorer this close to the member it follows goes on to the next one
NEST_ARRIVAL = 0.35  # a homeward explorer following blue this close, seeing no yellow, is at the nest
FOLDED = np.radians(60.0)  # a member whose two neighbours are closer together than this (in angle) leaves


class Behaviour(IntEnum):
    """The controller's four states (paper 4); the renderer colours robots by these values."""

    SEARCH = 0
    EXPLORE = 1
    CHAIN = 2
    FINISHED = 3


SEARCH, EXPLORE, CHAIN, FINISHED = (int(b) for b in Behaviour)  # plain ints: enum lookups are slow in the hot path


_NO_TURN_STARTS = np.zeros(0, dtype=np.int64)  # the search walk's draws when nobody searches (not read)
_NO_TURN_SIGNS = np.zeros(0)


def previous_led(led: np.ndarray) -> np.ndarray:
    """LED of the chain position before `led` (towards the nest): yellow -> green -> blue -> yellow."""
    return (led - 2) % 3 + 1


class ChainController:
    """Reference policy: `reset(agents, seed)`, then `act(observations) -> actions` for all robots at once (or
    `act_array` on the observations as one array, for `ChainEnv.step_array`).

    `act` runs the numba kernels of `policies.controller_kernels`; with `use_kernels=False` it runs the numpy
    reference below (`transition`, `motion`), which the kernels reproduce (`tests/test_controller_kernels.py`).
    """

    def __init__(self, p_explore_to_chain: float = PAPER_PAIR[0], p_chain_to_explore: float = PAPER_PAIR[1],
                 seed: int | None = None, layout: ObservationLayout | None = None, use_kernels: bool = True,
                 **model_params: float) -> None:
        for name, p in (("p_explore_to_chain", p_explore_to_chain), ("p_chain_to_explore", p_chain_to_explore)):
            if not isinstance(p, (int, float)) or isinstance(p, bool) or not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} = {p!r} must be a probability in [0, 1]")
        self.p_explore_to_chain = float(p_explore_to_chain)
        self.p_chain_to_explore = float(p_chain_to_explore)
        self.model: ControllerParams = controller_params(**model_params)  # unpublished distances and gains
        self.layout = layout or ObservationLayout(ir_count=15, blobs_per_colour=4)
        self._ir_directions = self.layout.ir_directions  # (ir_count, 2)
        self._front_ir = self.layout.front_ir  # (k,) the sensors within 50 degrees of straight ahead
        self._seed = seed
        self.use_kernels = use_kernels
        self._kernel_constants = self._constants()
        self.agents: list[str] = []

    @property
    def params(self) -> dict[str, float]:
        return {"p_explore_to_chain": self.p_explore_to_chain, "p_chain_to_explore": self.p_chain_to_explore}

    def reset(self, agents: list[str], seed: int | None = None) -> None:
        """Start an episode: every robot searches. `seed` (or the constructor's) fixes all random draws."""
        n = len(agents)
        self.agents = list(agents)
        self._rng = np.random.default_rng(self._seed if seed is None else seed)
        self.behaviour = np.full(n, SEARCH, dtype=np.int64)  # (n,)
        self.follow = np.zeros(n, dtype=np.int64)  # (n,) LED followed (explore) or of the previous neighbour
        self.homeward = np.zeros(n, dtype=bool)  # (n,) explorer that left a chain, going back to the nest
        self.look = np.zeros(n, dtype=np.int64)  # (n,) steps one back at the nest still looks round for a chain
        self.circle_sign = self._rng.choice([-1.0, 1.0], size=n)  # (n,) way an explorer passes round members
        self.turn_steps = np.zeros(n, dtype=np.int64)  # (n,) control steps of on-the-spot turning left
        self.turn_sign = np.ones(n)  # (n,)

    @property
    def behaviours(self) -> np.ndarray:
        """Current behaviour of each robot, in agent order (for rendering and logging only)."""
        return self.behaviour.copy()

    def act(self, observations: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        actions = self.act_array(self._stack(observations))
        return {agent: actions[i] for i, agent in enumerate(self.agents)}

    def act_array(self, observations: np.ndarray) -> np.ndarray:
        """`act` at the array level (`ChainEnv.step_array`): the (n, layout.size) observations, row i agent i's,
        to the (n, 6) actions in the same order; the same actions and memory as `act` on the same numbers."""
        obs = self._checked(observations)
        if self.use_kernels:
            return self._kernel_act(obs)
        perception = Perception.from_observations(obs, self.layout)
        self.transition(perception)
        return make_actions(schemas.to_wheels(self.motion(perception)), self.leds())

    def _kernel_act(self, obs: np.ndarray) -> np.ndarray:
        """One step in the numba kernels, with the random draws of the numpy reference in its order."""
        n, ir_count, k, constants = len(obs), self.layout.ir_count, self.layout.blobs_per_colour, self._kernel_constants
        join_draw = self._rng.random(n)
        leave_draw = self._rng.random(n)
        any_search = controller_kernels.transition(obs, ir_count, k, self.behaviour, self.follow, self.homeward,
                                                   self.look, join_draw, leave_draw, constants)
        starts, signs = schemas.search_turn_draws(self._rng, n) if any_search else (_NO_TURN_STARTS, _NO_TURN_SIGNS)
        actions = np.empty((n, ACTION_LAYOUT.size), dtype=np.float32)
        controller_kernels.act(obs, ir_count, k, self.behaviour, self.follow, self.homeward, self.circle_sign,
                               self.turn_steps, self.turn_sign, starts, signs, self._front_ir, self._ir_directions,
                               constants, actions)
        return actions

    def _constants(self) -> np.ndarray:
        """The constants the kernels read, in `controller_kernels.CONSTANT_NAMES` order."""
        m = self.model
        values = {"p_explore_to_chain": self.p_explore_to_chain, "p_chain_to_explore": self.p_chain_to_explore,
                  "prey_finish_distance": PREY_FINISH_DISTANCE, "finished_hold": FINISHED_HOLD, "reached": REACHED,
                  "nest_arrival": NEST_ARRIVAL, "cos_folded": np.cos(FOLDED), "chain_spacing": m.chain_spacing,
                  "spacing_deadband": m.spacing_deadband, "cos_align_below": np.cos(schemas.ALIGN_BELOW),
                  "avoid_gain": schemas.AVOID_GAIN, "align_gain": m.align_gain, "stop_below": schemas.STOP_BELOW,
                  "obstacle_ir": schemas.OBSTACLE_IR, "successor_distance": schemas.SUCCESSOR_DISTANCE,
                  "tail_prey_pull": m.tail_prey_pull, "max_turn": schemas.MAX_TURN,
                  "turn_saturation": schemas.TURN_SATURATION, "orbit_radius": m.orbit_radius,
                  "finished_reach": m.finished_reach, "prey_join_distance": m.prey_join_distance,
                  "nest_look_steps": m.nest_look_steps}
        return np.array([values[name] for name in controller_kernels.CONSTANT_NAMES], dtype=np.float64)

    def _stack(self, observations: dict[str, np.ndarray]) -> np.ndarray:
        self._require_reset()
        missing = [a for a in self.agents if a not in observations]
        if missing:
            raise ValueError(f"no observation for agent(s) {missing}")
        return np.stack([observations[a] for a in self.agents])

    def _checked(self, observations: np.ndarray) -> np.ndarray:
        """The observation matrix, refused unless reset ran and it holds one row of the layout's size per agent."""
        self._require_reset()
        obs = np.asarray(observations)
        if obs.ndim != 2 or len(obs) != len(self.agents):
            raise ValueError(f"observations have shape {obs.shape}, expected one row per agent "
                             f"({len(self.agents)}, {self.layout.size})")
        if obs.shape[1] != self.layout.size:
            raise ValueError(f"observations have {obs.shape[1]} values, the controller's layout expects "
                             f"{self.layout.size}; pass layout=env.layout")
        return obs

    def _require_reset(self) -> None:
        if not self.agents:
            raise RuntimeError("call reset(agents, seed) before act()")

    def leds(self) -> np.ndarray:
        """(n,) LED per robot: chain members and finished robots show the colour after their previous neighbour."""
        lit = (self.behaviour == CHAIN) | (self.behaviour == FINISHED)
        return np.where(lit, next_led(self.follow), Led.OFF)

    # --- transitions (Fig. 4); every rule reads the behaviour at the start of the step ---
    def transition(self, p: Perception) -> None:
        was = self.behaviour.copy()
        join_draw = self._rng.random(p.n)
        leave_draw = self._rng.random(p.n)
        self._search_transitions(p, was == SEARCH)
        self._explore_transitions(p, was == EXPLORE, join_draw)
        self._chain_transitions(p, was == CHAIN, was == FINISHED, leave_draw)

    def _search_transitions(self, p: Perception, search: np.ndarray) -> None:
        start = search & p.sees_chain  # the nest counts as a chain member; the prey is ignored
        self._become(start, EXPLORE)
        self.follow[start] = p.nearest_chain_led[start]
        self.homeward[start] = False
        self.look[start] = 0

    def _explore_transitions(self, p: Perception, explore: np.ndarray, join_draw: np.ndarray) -> None:
        lost = explore & ~p.sees_chain
        self._become(lost, SEARCH)
        explore = explore & ~lost
        prey_seen = p.seen[:, RED]  # Fig. 4's prey transitions hold for every explorer, homeward ones too
        finish = explore & prey_seen & (p.distance[:, RED] < PREY_FINISH_DISTANCE)
        self._become(finish, FINISHED)
        # Prey farther than 0.30 m (paper 4, Explore -> Chain (ii)): the explorer joins as the next member of the
        # chain it follows, once that member is measured farther than `prey_join_distance` (default 0: at once).
        join_at_prey = (explore & prey_seen & ~finish & p.sees(self.follow)
                        & (p.distance_to(self.follow) > self.model.prey_join_distance))
        self._become(join_at_prey, CHAIN)
        explore = explore & ~finish & ~join_at_prey
        reacquire = explore & ~p.sees(self.follow)
        self.follow[reacquire] = p.nearest_chain_led[reacquire]
        outward = explore & ~self.homeward
        ahead = next_led(self.follow)
        reached = p.distance_to(self.follow) < REACHED  # passing the followed member: go on to the next
        advance = outward & (reached | ~p.sees(self.follow)) & p.linked(self.follow, ahead, schemas.SUCCESSOR_DISTANCE)
        self.follow[advance] = ahead[advance]
        self.look[advance] = 0
        # the tail is reached when the followed member is the only chain member in view (paper 4); one back at the
        # nest from a chain it left first passes round the nest for `nest_look_steps` ("it moves back to the nest
        # from where it can then start to follow a different chain"; "If there is no chain, it will ... start a
        # new chain itself", paper 4)
        at_tail = outward & ~advance & p.sees(self.follow) & (p.chain_count == 1)
        looking = at_tail & (self.look > 0)
        self.look[looking] -= 1
        self._become(at_tail & ~looking & (join_draw < self.p_explore_to_chain), CHAIN)
        homeward = explore & self.homeward
        behind = previous_led(self.follow)
        back = homeward & (reached | ~p.sees(self.follow)) & p.linked(self.follow, behind, schemas.SUCCESSOR_DISTANCE)
        self.follow[back] = behind[back]
        at_nest = (homeward & ~back & (self.follow == Led.BLUE) & (p.distance_to(self.follow) < NEST_ARRIVAL)
                   & ~p.seen[:, Led.YELLOW])
        self.homeward[at_nest] = False
        self.look[at_nest] = int(self.model.nest_look_steps)

    def _chain_transitions(self, p: Perception, chain: np.ndarray, finished: np.ndarray,
                           leave_draw: np.ndarray) -> None:
        # Chain -> Search when the previous neighbour is lost (paper 4); finished robots too (docs/model.md).
        lost_previous = (chain | finished) & ~p.sees(self.follow)
        self._become(lost_previous, SEARCH)
        # A member whose neighbours lie within FOLDED of each other is folded back on its chain; in a loop of
        # members (no tail, so nobody ever leaves) one always is. It leaves for search (docs/model.md).
        own = next_led(self.follow)
        successor = schemas.has_successor(p, self.follow)
        folded = (chain & ~lost_previous & successor
                  & (np.sum(p.toward(self.follow) * p.toward(next_led(own)), axis=1) > np.cos(FOLDED)))
        self._become(folded, SEARCH)
        at_tail = chain & ~lost_previous & ~folded & ~successor
        leave = at_tail & (leave_draw < self.p_chain_to_explore)
        self._become(leave, EXPLORE)
        self.homeward[leave] = True

    def _become(self, mask: np.ndarray, behaviour: int) -> None:
        self.behaviour[mask] = behaviour

    # --- motion: one vectorised function per behaviour, selected per robot ---
    def motion(self, p: Perception) -> np.ndarray:
        """(n, 2) desired-motion vectors: the active behaviour's schemas plus collision avoidance."""
        by_behaviour = {SEARCH: self._search, EXPLORE: self._explore, CHAIN: self._chain,
                        FINISHED: self._finished}
        vectors = np.zeros((p.n, 2))
        for behaviour, schema in by_behaviour.items():
            mask = self.behaviour == behaviour
            if mask.any():
                vectors[mask] = schema(p)[mask]
        return vectors + schemas.collision_avoidance(p, self._ir_directions)

    def _search(self, p: Perception) -> np.ndarray:
        """Random walk: straight ahead; on an obstacle in front, turn on the spot for a random while."""
        return schemas.search_walk(p, self.behaviour == SEARCH, self._front_ir, self.turn_steps, self.turn_sign,
                                   self._rng)

    def _explore(self, p: Perception) -> np.ndarray:
        """Move along the chain (paper 4: "an explorer moves along a chain towards its tail"): round the followed
        member, at `orbit_radius`, to its far side from the neighbour it came from, outward or homeward. An outward
        explorer heads for a prey in view (to finish next to it). A homeward one does not: "In case a robot
        becomes an explorer by leaving a chain, it moves back to the nest" (paper 4)."""
        came_from = np.where(self.homeward, next_led(self.follow), previous_led(self.follow))
        along = schemas.pass_along(p, self.follow, came_from, self.circle_sign, self.model.orbit_radius)
        to_prey = p.seen[:, RED] & ~self.homeward
        return np.where(to_prey[:, None], schemas.approach(p.direction[:, RED]), along)

    def _chain(self, p: Perception) -> np.ndarray:
        """Hold chain spacing to the previous neighbour, align with a successor, lean a tail towards the prey."""
        return schemas.hold_chain(p, self.follow, self.model)

    def _finished(self, p: Perception) -> np.ndarray:
        """Stay by the prey (close in until the centre is FINISHED_HOLD away) while the previous neighbour is within
        `finished_reach`, and keep chain spacing to it, so that the two keep seeing each other."""
        in_reach = p.distance_to(self.follow) <= self.model.finished_reach  # never close in at the cost of the link
        closing = p.seen[:, RED] & (p.distance[:, RED] > FINISHED_HOLD) & in_reach
        vectors = np.where(closing[:, None], schemas.approach(p.direction[:, RED]), 0.0)
        return vectors + schemas.keep_distance(p.toward(self.follow), p.distance_to(self.follow), self.model)
