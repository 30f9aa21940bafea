"""The behaviour-level actions in compiled code: `BehaviourExecutor`'s primitives and `BehaviourActions`' held
decisions over a `chainenv.batch_env.BatchEnv`.

`execute` is the compiled twin of `BehaviourExecutor.__call__` (the numpy reference, which stays the readable
definition): the same follow-colour memory, and the same motor schemas, which are the reference controller's own
kernels (`policies.controller_kernels`: search walk, orbit, chain holding, collision avoidance, wheel speeds). Given
the same observations, choices and draws, both give the same actions and memory
(tests/test_behaviour_kernels.py). `run_decisions` holds every env's choices for `decision_steps` control steps (fewer
where an episode ends), summing the rewards, as `BehaviourActions.step` does.

Draws: the numpy executor draws its search-walk numbers from a numpy generator; here each env has its own
xoshiro256** stream (`chainenv.batch_kernels`), seeded from the env's reset seed, so an env's run depends on its
seeds alone, and its draws differ from the numpy executor's.
"""

from __future__ import annotations

import dataclasses

import numba
import numpy as np

from chainenv import batch_env, kernels
from chainenv import batch_kernels as bk
from chainenv.batch import stream_state
from chainenv.batch_env import RUNNING, BatchEnv
from policies import controller_kernels as ck
from policies import schemas
from policies.behaviour_wrapper import EXECUTOR_SEED_STREAM, PRIMITIVE_PARAMS, Primitive, check_explore
from policies.controller import ChainController
from policies.params import ControllerParams

_jit = numba.njit(cache=True, nogil=True)
_inline = numba.njit(cache=True, nogil=True, inline="always")  # compiled into its callers (run_decisions, and
# evaluation.engine_kernels' learned-policy loop)

SEARCH, OUTWARD, HOMEWARD, HOLD, APPROACH_PREY = 0, 1, 2, 3, 4  # `Primitive`, restated for numba's cache
TURN_LOW, TURN_HIGH = 3, 15  # `schemas.SEARCH_TURN_STEPS`, restated for numba's cache
if tuple(Primitive) != (SEARCH, OUTWARD, HOMEWARD, HOLD, APPROACH_PREY) or (TURN_LOW, TURN_HIGH) != \
        schemas.SEARCH_TURN_STEPS:
    raise ImportError("policies.behaviour_kernels is out of step with Primitive or schemas.SEARCH_TURN_STEPS")
DEPENDENCY_DIGEST = bk.source_digest(kernels, bk, batch_env, ck)


EXPLORE_ALONG = len(ck.CONSTANT_NAMES)  # the executor's constants end with 1.0 for explore 'along', 0.0 'orbit'


def executor_constants(params: ControllerParams = PRIMITIVE_PARAMS, explore: str = "orbit") -> np.ndarray:
    """The controller kernels' constants (`controller_kernels.CONSTANT_NAMES`) with the primitives' distances and
    gains (`PRIMITIVE_PARAMS`, or a model card's `policies.learned.SCHEMA_PARAMS`), then the explore motion
    (`behaviour_wrapper.EXPLORE_MOTIONS`) at `EXPLORE_ALONG`; the transition probabilities in it are unused."""
    check_explore(explore)
    constants = ChainController(**dataclasses.asdict(params))._kernel_constants
    return np.append(constants, 1.0 if explore == "along" else 0.0)


def _build(digest: int) -> None:
    """Define the kernels as closures over `digest`; they find each other as module globals (see
    `evaluation.engine_kernels._build`)."""
    global _update_follow, execute, act, run_decisions

    @_jit
    def _update_follow(obs: np.ndarray, i: int, ir_count: int, k: int, choice: int, follow: np.ndarray,
                       previous: int, reached_below: float, along: bool, link: float) -> bool:
        """`BehaviourExecutor._update_follow` for robot i: take the nearest chain colour when HOLD starts or the
        followed one is lost; OUTWARD and HOMEWARD go on to the next (previous) colour once the followed member
        is reached (with `along`, only to one within `link` of it). Returns whether the followed colour is in
        view."""
        _ = digest
        f = follow[i]
        lost = f == 0 or not ck._sees(obs, i, ir_count, k, f)  # LED 0 is no colour
        if lost or (choice == HOLD and previous != HOLD):
            f = ck.nearest_chain_led(obs, i, ir_count, k)
        reached = f != 0 and ck._distance_to(obs, i, ir_count, k, f) < reached_below
        onward = ck._next_led(f) if choice == OUTWARD else ck._previous_led(f)
        if reached and (choice == OUTWARD or choice == HOMEWARD) and (
                ck._linked(obs, i, ir_count, k, f, onward, link) if along else ck._sees(obs, i, ir_count, k, onward)):
            f = onward
        follow[i] = f
        return f != 0 and ck._sees(obs, i, ir_count, k, f)

    @_jit
    def execute(obs: np.ndarray, choices: np.ndarray, follow: np.ndarray, previous: np.ndarray,
                circle_sign: np.ndarray, turn_steps: np.ndarray, turn_sign: np.ndarray, starts: np.ndarray,
                signs: np.ndarray, front_ir: np.ndarray, ir_directions: np.ndarray, c: np.ndarray,
                actions: np.ndarray) -> None:
        """`BehaviourExecutor.__call__`: observations (n, size) and primitives (n,) -> actions (n, 6) float32,
        updating the memory (follow, previous, the search walk's turn_steps and turn_sign) in place. starts and
        signs (n,) are the search walk's draws (read only for searchers, as `schemas.search_turn_draws` gives
        them); c: `executor_constants()`."""
        _ = digest
        ir_count = ir_directions.shape[0]
        k = (obs.shape[1] - ir_count - ck.N_LEDS) // (ck.N_COLOURS * ck.BLOB_FIELDS)
        for i in range(obs.shape[0]):
            choice = choices[i]
            along = c[EXPLORE_ALONG] > 0.5
            tracked = _update_follow(obs, i, ir_count, k, choice, follow, previous[i], c[ck.REACHED], along,
                                     c[ck.SUCCESSOR_DISTANCE])
            f = follow[i]
            x, y = 1.0, 0.0  # straight ahead: an outward or homeward robot that tracks nothing, no prey in view
            if choice == SEARCH:
                x, y = ck._search_walk(obs, i, turn_steps, turn_sign, starts, signs, front_ir, c[ck.OBSTACLE_IR])
            elif (choice == OUTWARD or choice == HOMEWARD) and tracked and along:
                came_from = ck._previous_led(f) if choice == OUTWARD else ck._next_led(f)
                x, y = ck._pass_along(obs, i, ir_count, k, f, came_from, circle_sign[i], c[ck.ORBIT_RADIUS],
                                      c[ck.SUCCESSOR_DISTANCE])
            elif (choice == OUTWARD or choice == HOMEWARD) and tracked:
                x, y = ck._circle(obs, i, ir_count, k, f, circle_sign[i], c[ck.ORBIT_RADIUS])
            elif choice == HOLD:
                x, y = ck._hold_chain(obs, i, ir_count, k, f, c) if tracked else (0.0, 0.0)
            elif choice == APPROACH_PREY and ck._sees(obs, i, ir_count, k, ck.RED):
                x, y = 1.0 * ck._nearest(obs, i, ir_count, k, ck.RED, 0), 1.0 * ck._nearest(obs, i, ir_count, k,
                                                                                            ck.RED, 1)
            led = ck._next_led(f) if choice == HOLD and tracked else 0
            ck.write_action(obs, i, ir_count, x, y, led, ir_directions, c, actions)
            previous[i] = choice

    @_inline
    def act(obs: np.ndarray, choices: np.ndarray, b: int, memory: tuple, fixed: tuple, work: tuple) -> None:
        """One control step of env b's primitives: the search walk's draws from b's stream when some robot
        searches (as the numpy executor draws them), then `execute` into work[2], the actions (n, 6) float32.
        memory, fixed and work as `run_decisions` takes them."""
        _ = digest
        follow, previous, circle_sign, turn_steps, turn_sign, streams = memory
        front_ir, ir_directions, c = fixed
        starts, signs, actions = work[0], work[1], work[2]
        rng = streams[b]
        n = choices.shape[0]
        searching = False
        for i in range(n):
            searching = searching or choices[i] == SEARCH
        if searching:
            for i in range(n):
                starts[i] = TURN_LOW + int(bk.uniform(rng) * (TURN_HIGH - TURN_LOW))
            for i in range(n):
                signs[i] = -1.0 if bk.uniform(rng) < 0.5 else 1.0
        execute(obs, choices, follow[b], previous[b], circle_sign[b], turn_steps[b], turn_sign[b], starts, signs,
                front_ir, ir_directions, c, actions)

    @_jit
    def run_decisions(w: tuple, params: np.ndarray, ir_offsets: np.ndarray, high: np.ndarray, obs: np.ndarray,
                      sense: tuple, phys: tuple, episode: tuple, wheels: np.ndarray, choices: np.ndarray,
                      memory: tuple, fixed: tuple, work: tuple, decision_steps: int, rewards: np.ndarray,
                      status: np.ndarray) -> None:
        """Every env b runs choices[b] (n,) for up to `decision_steps` control steps (`BehaviourActions.step`):
        rewards[b] is their sum, status[b] the env's status after the last.

        memory: per env (B, n) follow, previous, circle_sign, turn_steps, turn_sign and (B, 4) the draw streams;
        fixed: front_ir, ir_directions, the constants; work: starts, signs (n,), actions (n, 6) float32 and float64.
        """
        _ = digest
        actions, matrix = work[2], work[3]
        n = choices.shape[1]
        for b in range(choices.shape[0]):
            total = 0.0
            state = RUNNING
            for _ in range(decision_steps):
                act(obs[b], choices[b], b, memory, fixed, work)
                for i in range(n):
                    for j in range(actions.shape[1]):
                        matrix[i, j] = actions[i, j]
                reward, state = batch_env.env_step(w, b, matrix, params, ir_offsets, high, obs, sense, phys,
                                                   episode, wheels)
                total += reward
                if state != RUNNING:
                    break
            rewards[b] = total
            status[b] = state


_build(DEPENDENCY_DIGEST)


def executor_memory(size: int, n: int) -> tuple:
    """The primitives' memory of `size` envs of n robots, as `run_decisions` and `act` take it: per env (size, n)
    follow, previous, circle_sign, turn_steps, turn_sign, and (size, 4) the draw streams."""
    return (np.zeros((size, n), dtype=np.int64), np.full((size, n), -1, dtype=np.int64), np.ones((size, n)),
            np.zeros((size, n), dtype=np.int64), np.ones((size, n)), np.zeros((size, 4), dtype=np.uint64))


def executor_work(n: int) -> tuple:
    """`act`'s work arrays for n robots: the search walk's draws starts and signs (n,), the actions (n, 6) float32."""
    return np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros((n, 6), dtype=np.float32)


def forget(memory: tuple, b: int) -> None:
    """Env b's memory as `BehaviourExecutor.reset` leaves it; the circle signs are the next draws of b's stream."""
    follow, previous, circle_sign, turn_steps, turn_sign, streams = memory
    follow[b] = 0
    previous[b] = -1
    circle_sign[b] = [-1.0 if bk.uniform(streams[b]) < 0.5 else 1.0 for _ in range(follow.shape[1])]
    turn_steps[b] = 0
    turn_sign[b] = 1.0


class BatchBehaviours:
    """Primitive choices (B, n) for a `BatchEnv`, each held for `decision_steps` control steps, in one call."""

    def __init__(self, env: BatchEnv, decision_steps: int = 1, params: ControllerParams = PRIMITIVE_PARAMS,
                 explore: str = "orbit") -> None:
        """`params` and `explore` are the primitives' schema parameters and explore motion (`executor_constants`;
        a model card's `schema_params` and `explore`)."""
        if isinstance(decision_steps, bool) or not isinstance(decision_steps, int) or decision_steps < 1:
            raise ValueError(f"decision_steps = {decision_steps!r} must be a positive int")
        self.env = env
        self.decision_steps = decision_steps
        self.memory = executor_memory(env.size, env.n_robots)
        self.fixed = (env.layout.front_ir, env.layout.ir_directions, executor_constants(params, explore))
        self.work = (*executor_work(env.n_robots), np.zeros((env.n_robots, 6)))
        self._seeded = np.zeros(env.size, dtype=bool)

    def reset(self, b: int, seed: int | None = None) -> None:
        """Forget env b's memory, as `BehaviourExecutor.reset`: a seed restarts its draw stream, None continues
        it; the circle signs are its first draws."""
        streams = self.memory[5]
        if seed is not None:
            streams[b] = stream_state(seed, EXECUTOR_SEED_STREAM)
        elif not self._seeded[b]:  # never seeded: fresh entropy, as a new `BehaviourExecutor`
            streams[b] = np.random.SeedSequence().generate_state(4, dtype=np.uint64)
        self._seeded[b] = True
        forget(self.memory, b)

    def step(self, choices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Run choices (B, n) of `Primitive` values in every env; returns (summed rewards (B,), status (B,)),
        views that the next step overwrites. Every env must be running."""
        choices = np.asarray(choices)
        expected = (self.env.size, self.env.n_robots)
        if choices.shape != expected or choices.dtype.kind not in "iu":
            raise ValueError(f"choices of shape {choices.shape} ({choices.dtype}): expected integers of shape "
                             f"{expected}")
        bad = np.argwhere((choices < 0) | (choices >= len(Primitive)))
        if len(bad):
            b, i = (int(v) for v in bad[0])
            raise ValueError(f"choice of robot_{i} in env {b} (slot {b * self.env.n_robots + i}) is "
                             f"{int(choices[b, i])}, not a primitive 0..{len(Primitive) - 1}")
        env = self.env
        env.check_running()
        w = env.world
        run_decisions(w.arrays, w.params, w.ir_offsets, w.high, w.obs, w.sense, w.physics, env.episode, env.wheels,
                      np.ascontiguousarray(choices, dtype=np.int64), self.memory, self.fixed, self.work,
                      self.decision_steps, env.rewards, env.status)
        return env.rewards, env.status
