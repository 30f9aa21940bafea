"""The compiled trial loop: B envs of `chainenv.batch` driven by the reference controller's own kernels.

Each call advances every running env by up to `n_steps` control steps: the controller's step
(`policies.controller_kernels.transition` and `act`, the very functions `ChainController` calls, with draws from
the env's policy stream), the physics, the path test and success bookkeeping, the measures at the requested steps,
then the next observation. An env that succeeds or reaches its time limit stops; the driver (`evaluation.engine`)
collects it and lays out the next trial in its slot. `run_learned` is the same loop for a learned model
(`evaluation.learned_engine`): one forward pass per control step over the robots of every running env
(`policies.learned_kernels`), then each env's decisions, the primitives (`policies.behaviour_kernels.act`) and the
same physics, path test and measures (`finish_step`, shared by both loops).

numba's disk cache does not notice when a function this loop calls changes in another module, so the loop's
functions are built as closures over a digest of those modules' sources (`DEPENDENCY_DIGEST`,
`batch_kernels.source_digest`; `LEARNED_DIGEST` for the learned loop): any change to the controller's, the sensors',
the batch physics', the primitives' or the network's kernels compiles them afresh.
"""

from __future__ import annotations

import numba
import numpy as np

from chainenv import batch_kernels as bk
from chainenv import kernels
from policies import behaviour_kernels as pk
from policies import controller_kernels as ck
from policies import learned_kernels as lk

_jit = numba.njit(cache=True, nogil=True)
_inline = numba.njit(cache=True, nogil=True, inline="always")  # compiled into the caller: a call would pass the
# batch's tuples of arrays as hundreds of separate arguments, once per control step (see `batch_kernels`)

EMPTY, RUNNING, SUCCEEDED, TRUNCATED = 0, 1, 2, 3  # slot status
SAMPLE_FIELDS = ("exploration", "chain_robots", "chain_reach", "n_chains", "n_search", "n_explore", "n_chain",
                 "n_finished")
SEARCH = ck.SEARCH
N_LEDS, N_COLOURS, BLOB_FIELDS = ck.N_LEDS, ck.N_COLOURS, ck.BLOB_FIELDS
CONTROLLER_BEARINGS = 1  # the controller reads the bearing of each colour's nearest blob only (`ck._nearest`)
TURN_LOW, TURN_HIGH = 3, 15  # schemas.SEARCH_TURN_STEPS, restated for the cache (checked in evaluation.engine)
FULL_BEARINGS = -1  # a learned policy reads every blob's bearing
DEPENDENCY_DIGEST = bk.source_digest(kernels, bk, ck)
LEARNED_DIGEST = bk.source_digest(kernels, bk, ck, pk, lk)  # the learned-policy loop's callees


@numba.njit(cache=True, nogil=True)
def tolerant_update(state: np.ndarray, now: float, has_path: bool, limits: np.ndarray) -> None:
    """`measures.TolerantHold.update` on one slot's state [since, last, completion] (NaN for None; last starts at
    -inf); limits = [required, longest_step] of a `TolerantHold`."""
    if not np.isnan(state[2]) or not has_path:
        return
    if np.isnan(state[0]) or now - state[1] > limits[1]:
        state[0] = now
    state[1] = now
    if now - state[0] >= limits[0]:
        state[2] = state[0]


def _build(digest: int) -> None:
    """Define this module's kernels as closures over `digest`. They find each other as module globals, not as
    closure cells: numba pickles closure values into its cache key, and a dispatcher's pickle differs per process."""
    global _mark_explored, _measure, begin, first_observation, finish_step, controller_transition, \
        controller_act, _control_step, run
    @_jit
    def _mark_explored(w: tuple, b: int, grid: np.ndarray, cell_size: float, half_size: float) -> None:
        """`measures.ExplorationGrid.update`: cells whose centre lies within the red range of a lit robot."""
        _ = digest
        pos, leds, ranges = w[0][b], w[8][b], w[5][b]
        m = grid.shape[0]
        for i in range(pos.shape[0]):
            if leds[i] == 0:
                continue
            radius = ranges[i, 0]
            reach = int(np.ceil(radius / cell_size)) + 1
            hx = int(np.floor((pos[i, 0] + half_size) / cell_size))
            hy = int(np.floor((pos[i, 1] + half_size) / cell_size))
            for ix in range(max(0, hx - reach), min(m, hx + reach + 1)):
                dx = (-half_size + (ix + 0.5) * cell_size) - pos[i, 0]
                for iy in range(max(0, hy - reach), min(m, hy + reach + 1)):
                    dy = (-half_size + (iy + 0.5) * cell_size) - pos[i, 1]
                    if dx * dx + dy * dy <= radius * radius:
                        grid[ix, iy] = True

    @_inline
    def _measure(w: tuple, b: int, behaviour: np.ndarray, meas: tuple) -> None:
        """The tolerant path test, then mark the explored cells and, at a requested step, record a sample
        (`SAMPLE_FIELDS`; the behaviour counts from `behaviour` (n,), the controller's, or none from an empty
        array)."""
        _ = digest
        tolerant_update(meas[6][b], w[13][b], not np.isnan(w[15][b]), meas[7])
        if not meas[0][b]:  # before unpacking the tuple: most trials take no samples
            return
        _, grid, geometry, sample_steps, n_samples, samples, _, _ = meas
        _mark_explored(w, b, grid[b], geometry[0], geometry[1])
        k = n_samples[b]
        if k >= sample_steps.shape[1] or sample_steps[b, k] != w[14][b]:
            return
        explored = 0
        for ix in range(grid.shape[1]):
            for iy in range(grid.shape[2]):
                explored += grid[b, ix, iy]
        robots, reach, n_chains = bk.chain_measures(w, b)
        samples[b, k, 0] = explored / (grid.shape[1] * grid.shape[2])
        samples[b, k, 1] = robots
        samples[b, k, 2] = reach
        samples[b, k, 3] = n_chains
        for kind in range(4):
            samples[b, k, 4 + kind] = 0
        for i in range(behaviour.shape[0]):
            samples[b, k, 4 + behaviour[i]] += 1
        n_samples[b] = k + 1

    @_jit
    def begin(w: tuple, b: int, params: np.ndarray, ir_offsets: np.ndarray, high: np.ndarray, obs: np.ndarray,
              sense: tuple, ctrl: tuple, meas: tuple) -> None:
        """Start the trial laid out in slot b: the path test and measures at time 0, the first observation, and the
        controller's memory as `ChainController.reset` leaves it (circle signs from the policy stream)."""
        _ = digest
        behaviour, follow, homeward, circle_sign, turn_steps, turn_sign, rng = (ctrl[0][b], ctrl[1][b], ctrl[2][b],
                                                                                ctrl[3][b], ctrl[4][b], ctrl[5][b],
                                                                                ctrl[7][b])
        for i in range(behaviour.shape[0]):
            behaviour[i] = SEARCH
            follow[i] = 0
            homeward[i] = False
            ctrl[10][b][i] = 0
            circle_sign[i] = -1.0 if bk.uniform(rng) < 0.5 else 1.0
            turn_steps[i] = 0
            turn_sign[i] = 1.0
        first_observation(w, b, params, ir_offsets, high, obs, sense, behaviour, meas, CONTROLLER_BEARINGS)

    @_inline
    def first_observation(w: tuple, b: int, params: np.ndarray, ir_offsets: np.ndarray, high: np.ndarray,
                          obs: np.ndarray, sense: tuple, behaviour: np.ndarray, meas: tuple, bearings: int) -> None:
        """The start of slot b's trial after its policy's memory: the path test and measures at time 0, then the
        first observation (`bk.observe`'s `bearings`)."""
        _ = digest
        bk.track_path(w, b, params)
        _measure(w, b, behaviour, meas)
        bk.observe(w, b, params, ir_offsets, high, obs[b], sense, bearings)

    @_inline
    def finish_step(w: tuple, b: int, wheels: np.ndarray, params: np.ndarray, ir_offsets: np.ndarray,
                    high: np.ndarray, o: np.ndarray, sense: tuple, phys: tuple, behaviour: np.ndarray, meas: tuple,
                    max_steps: np.ndarray, bearings: int) -> int:
        """The rest of slot b's control step once its wheels (n, 2) and LEDs are set: the physics, the path test
        and measures, then the slot's status and, while it runs, its next observation o (n, size)."""
        _ = digest
        bk.physics_step(w, b, wheels, params, phys)
        succeeded = bk.track_path(w, b, params)
        _measure(w, b, behaviour, meas)
        if succeeded:
            return SUCCEEDED
        if w[14][b] >= max_steps[b]:
            return TRUNCATED
        bk.observe(w, b, params, ir_offsets, high, o, sense, bearings)
        return RUNNING

    @_inline
    def controller_transition(o: np.ndarray, b: int, ctrl: tuple, join: np.ndarray, leave: np.ndarray) -> bool:
        """`ChainController`'s transitions (its kernel `transition`) for slot b's robots, observations o (n, size),
        with the given draws; returns whether any robot now searches."""
        _ = digest
        ir_count = ctrl[9].shape[0]
        k = (o.shape[1] - ir_count - N_LEDS) // (N_COLOURS * BLOB_FIELDS)
        return ck.transition(o, ir_count, k, ctrl[0][b], ctrl[1][b], ctrl[2][b], ctrl[10][b], join, leave,
                             ctrl[6][b])

    @_inline
    def controller_act(o: np.ndarray, b: int, ctrl: tuple, starts: np.ndarray, signs: np.ndarray,
                       actions: np.ndarray, wheels: np.ndarray, leds: np.ndarray) -> None:
        """`ChainController`'s motion and LEDs (its kernel `act`) for slot b, then the env's split of the actions
        into wheels (n, 2) and LEDs (n,)."""
        _ = digest
        ir_count = ctrl[9].shape[0]
        k = (o.shape[1] - ir_count - N_LEDS) // (N_COLOURS * BLOB_FIELDS)
        ck.act(o, ir_count, k, ctrl[0][b], ctrl[1][b], ctrl[2][b], ctrl[3][b], ctrl[4][b], ctrl[5][b], starts, signs,
               ctrl[8], ctrl[9], ctrl[6][b], actions)
        bk.split_actions(actions, wheels, leds)

    @_inline
    def _control_step(w: tuple, b: int, params: np.ndarray, ir_offsets: np.ndarray, high: np.ndarray,
                      obs: np.ndarray, sense: tuple, phys: tuple, ctrl: tuple, meas: tuple, work: tuple,
                      max_steps: np.ndarray) -> int:
        """One control step of slot b with the reference controller; returns the slot's status after it.

        The draws come from the slot's policy stream in `ChainController`'s order: join and leave draws (n each),
        then, if anybody searches, turn lengths in [TURN_LOW, TURN_HIGH) and turn signs (n each)."""
        _ = digest
        join, leave, starts, signs, actions, wheels = work
        rng = ctrl[7][b]
        o = obs[b]
        n = o.shape[0]
        for i in range(n):
            join[i] = bk.uniform(rng)
        for i in range(n):
            leave[i] = bk.uniform(rng)
        if controller_transition(o, b, ctrl, join, leave):
            for i in range(n):
                starts[i] = TURN_LOW + int(bk.uniform(rng) * (TURN_HIGH - TURN_LOW))
            for i in range(n):
                signs[i] = -1.0 if bk.uniform(rng) < 0.5 else 1.0
        controller_act(o, b, ctrl, starts, signs, actions, wheels, w[8][b])
        return finish_step(w, b, wheels, params, ir_offsets, high, o, sense, phys, ctrl[0][b], meas, max_steps,
                           CONTROLLER_BEARINGS)

    @_jit
    def run(w: tuple, params: np.ndarray, ir_offsets: np.ndarray, high: np.ndarray, obs: np.ndarray, sense: tuple,
            phys: tuple, ctrl: tuple, meas: tuple, work: tuple, status: np.ndarray, max_steps: np.ndarray,
            n_steps: int) -> int:
        """Advance every running slot by up to n_steps control steps; returns the env-steps done."""
        done = 0 * digest  # keys the cache on the callees' sources (see the module docstring)
        for b in range(status.shape[0]):
            for _ in range(n_steps):
                if status[b] != RUNNING:
                    break
                status[b] = _control_step(w, b, params, ir_offsets, high, obs, sense, phys, ctrl, meas, work,
                                          max_steps)
                done += 1
        return done


_build(DEPENDENCY_DIGEST)


def _build_learned(digest: int) -> None:
    """The learned-policy loop, as closures over `digest` (its callees include the primitives' and the network's
    kernels, which the reference loop does not call)."""
    global begin_learned, run_learned

    @_jit
    def begin_learned(w: tuple, b: int, params: np.ndarray, ir_offsets: np.ndarray, high: np.ndarray,
                      obs: np.ndarray, sense: tuple, meas: tuple, no_behaviours: np.ndarray) -> None:
        """Start the trial laid out in slot b (its policy's memory is set by the driver): time 0's path test and
        measures, the first full observation."""
        _ = digest
        first_observation(w, b, params, ir_offsets, high, obs, sense, no_behaviours, meas, FULL_BEARINGS)

    @_jit
    def run_learned(w: tuple, params: np.ndarray, ir_offsets: np.ndarray, high: np.ndarray, obs: np.ndarray,
                    sense: tuple, phys: tuple, meas: tuple, status: np.ndarray, max_steps: np.ndarray, n_steps: int,
                    net: tuple, decide: tuple, memory: tuple, fixed: tuple, work: tuple) -> int:
        """Advance every running slot by up to n_steps control steps under a learned model; returns the env-steps
        done. Each control step makes one forward pass over the robots of every running slot that decides at it
        (every `decision_steps` steps of its trial), then, slot by slot, their decisions, the actions (the
        primitives' at the behaviours level), physics, path test and measures.

        net: the `learned_kernels.Network` arrays (weights, biases, layers), its inputs (B x n, input size) and
        `new_buffers`; decide: settings (behaviours level, deterministic, min_probability, decision_steps, previous
        primitive in the input, number of outputs, chain flags in the input, IR count, blobs per colour, leave
        tests in the input), per slot the primitives (B, n), the wheel actions (B, n, 6) float32, the sampling
        streams (B, 4), its first input row (B,) and the chain flags' hold memory (B, n) int8; memory and fixed: the
        primitives' (`behaviour_kernels.executor_memory`; front IR, IR directions, constants); work:
        `executor_work`'s arrays, wheels (n, 2), an empty behaviour array (learned policies report none), the
        sampling draws (n,) and probabilities (outputs,)."""
        done = 0 * digest
        weights, biases, layers, inputs, buffers = net
        settings, choices, held, streams, first_row, hold_states = decide
        behaviours, deterministic, floor = settings[0] > 0.0, settings[1] > 0.0, settings[2]
        every, with_previous, n_actions = int(settings[3]), settings[4] > 0.0, int(settings[5])
        with_flags, ir_count, k, with_tests = settings[6] > 0.0, int(settings[7]), int(settings[8]), settings[9] > 0.0
        actions, wheels, no_behaviours, draws, probabilities = work[2], work[3], work[4], work[5], work[6]
        n = obs.shape[1]
        for _ in range(n_steps):
            rows = 0
            for b in range(status.shape[0]):
                first_row[b] = -1
                if status[b] == RUNNING and w[14][b] % every == 0:
                    lk.model_input(obs[b], choices[b], w[14][b] > 0, with_previous, hold_states[b], with_flags,
                                   with_tests, ir_count, k, inputs, rows)
                    first_row[b] = rows
                    rows += n
            out = lk.forward(inputs, rows, weights, biases, layers, buffers)
            running = False
            for b in range(status.shape[0]):
                if status[b] != RUNNING:
                    continue
                running = True
                row = first_row[b]
                if behaviours:
                    if row >= 0:
                        if not deterministic:
                            lk.draw_uniforms(streams[b], draws)
                        lk.choose_primitives(out, row, n_actions, deterministic, floor, draws, probabilities,
                                             choices[b])
                        if with_flags:
                            lk.update_hold_memory(obs[b], choices[b], ir_count, k, hold_states[b])
                    pk.act(obs[b], choices[b], b, memory, fixed, work)
                    bk.split_actions(actions, wheels, w[8][b])
                else:
                    if row >= 0:
                        lk.wheel_actions(out, row, held[b])
                    bk.split_actions(held[b], wheels, w[8][b])
                status[b] = finish_step(w, b, wheels, params, ir_offsets, high, obs[b], sense, phys, no_behaviours,
                                        meas, max_steps, FULL_BEARINGS)
                done += 1
            if not running:
                break
        return done


_build_learned(LEARNED_DIGEST)
