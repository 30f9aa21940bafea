"""A learned model's decisions in compiled code, for many robots at once: the twin of `LearnedPolicy`'s decision.

`network_of(model)` takes the actor of an SB3 `ActorCriticPolicy` (the Linear layers of `mlp_extractor.policy_net`
with Tanh or ReLU between them, then `action_net`) as float32 arrays (`Network`); `forward` runs it over any number of
input rows in one call; `model_input` builds a robot's input row (its observation, then the one-hot of its previous
primitive and the chain flags when the card says so, `policies.learned.previous_one_hot`,
`policies.chain_flags`; `update_hold_memory` keeps the flags' memory); `choose_primitives` and `wheel_actions`
turn a robot's outputs into its decision, as `LearnedPolicy._decide` does: the most likely primitive, or one
sampled from the robot's stream with primitives less likely than `min_probability` never drawn (the likeliest
kept); at the wheels level the mean action, clipped to [-1, 1] as SB3's `predict` clips it.

Batch invariance: every row goes through the same instructions, whatever rows share its call. The first layer
goes row by row over the row's nonzero inputs (observations are mostly zeros); the others take rows in blocks of
four (a short last block padded with copies of its last row), each output one dot product whose summation order
the compiled code fixes. So a row's outputs are the same bits alone or among a thousand others, which keeps a
trial's result independent of its batch. The arithmetic is float32, as torch's, but not torch's bits:
the dot products' order is this kernel's and tanh is Eigen's rational approximation (float32 `ptanh`, within 2e-7
of tanh), so the probabilities agree with the model's to about 1e-6 (tests/test_learned_engine.py), and sampled
decisions agree with torch's wherever a draw is not within that of a boundary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from chainenv import batch_kernels as bk
from policies import controller_kernels as ck
from policies.behaviour_wrapper import Primitive
from policies.chain_flags import CHAIN_FLAGS, COS_FOLDED, FINISHED_HOLD, HOLDING, NOT_HOLDING
from policies.controller import PREY_FINISH_DISTANCE
from policies.schemas import SUCCESSOR_DISTANCE

_fast = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract", "reassoc"})
_jit = numba.njit(cache=True, nogil=True, error_model="numpy")  # no division checks, so that loops vectorise
_inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")

TANH, RELU, LINEAR = 0, 1, 2  # a layer's activation
ACTIVATIONS = {"Tanh": TANH, "ReLU": RELU}
ROW_BLOCK = 4  # rows per block of `_dense`
OUT_BLOCK = 2  # outputs per block of `_dense`: layer widths are padded to a multiple of it
OFFSET, BIAS, WIDTH, INPUTS, ACTIVATION = range(5)  # the columns of `Network.layers`


@dataclass(frozen=True)
class Network:
    """An MLP as flat float32 arrays: layer l's weights from `weights[OFFSET]`, (WIDTH, INPUTS) row-major, but the
    first layer's (INPUTS, WIDTH); its biases from `biases[BIAS]`; widths padded to a multiple of OUT_BLOCK with
    zeros; `outputs` is the real output size."""

    weights: np.ndarray  # (total,) float32
    biases: np.ndarray  # (total,) float32
    layers: np.ndarray  # (L, 5) int64: OFFSET, BIAS, WIDTH (padded), INPUTS, ACTIVATION
    outputs: int

    @property
    def input_size(self) -> int:
        return int(self.layers[0, INPUTS])

    @property
    def widest(self) -> int:
        return int(self.layers[:, WIDTH].max())


def network_of(model: Any) -> Network:
    """The actor of an SB3 PPO model (`model.policy`) as a `Network`; refuses, naming the part, a policy this kernel
    does not compute (another feature extractor, a layer other than Linear, Tanh or ReLU, squashed actions)."""
    policy = model.policy
    extractor = type(getattr(policy, "pi_features_extractor", policy.features_extractor)).__name__
    if extractor != "FlattenExtractor" or getattr(policy, "squash_output", False):
        raise ValueError(f"the model's policy has feature extractor {extractor} (squashed actions: "
                         f"{getattr(policy, 'squash_output', False)}): the compiled engine runs MLP actors on the "
                         "flat observation (FlattenExtractor, no squashing) only")
    layers: list[tuple[np.ndarray, np.ndarray, int]] = []
    for module in [*policy.mlp_extractor.policy_net, policy.action_net]:
        name = type(module).__name__
        if name == "Linear":
            layers.append((module.weight.detach().cpu().numpy(), module.bias.detach().cpu().numpy(), LINEAR))
        elif name in ACTIVATIONS and layers and layers[-1][2] == LINEAR:
            layers[-1] = (*layers[-1][:2], ACTIVATIONS[name])
        else:
            raise ValueError(f"the model's actor has a {name} layer where the compiled engine takes Linear layers, "
                             f"each followed by at most one of {', '.join(ACTIVATIONS)}")
    weights, biases, rows = [], [], []
    w_offset = b_offset = 0
    for weight, bias, activation in layers:
        width, inputs = weight.shape
        padded = -(-width // OUT_BLOCK) * OUT_BLOCK
        if rows and inputs != rows[-1][WIDTH]:  # the previous layer's padding reaches this one as zero inputs
            weight = np.pad(weight, ((0, 0), (0, rows[-1][WIDTH] - inputs)))
            inputs = weight.shape[1]
        weight = np.pad(weight, ((0, padded - width), (0, 0))).astype(np.float32)
        weights.append((weight if rows else weight.T).ravel())  # the first layer by input (`_sparse_first`)
        biases.append(np.pad(bias, (0, padded - width)).astype(np.float32))
        rows.append((w_offset, b_offset, padded, inputs, activation))
        w_offset += padded * inputs
        b_offset += padded
    if rows[-1][ACTIVATION] != LINEAR:
        raise ValueError("the model's action_net is followed by an activation: the compiled engine expects its "
                         "outputs as SB3 leaves them (logits or means)")
    return Network(np.concatenate(weights), np.concatenate(biases), np.array(rows, dtype=np.int64),
                   int(layers[-1][0].shape[0]))


@_fast
def _dense(x: np.ndarray, rows: int, weights: np.ndarray, bias: np.ndarray, out: np.ndarray) -> None:
    """out[:rows] = x[:rows] @ weights.T + bias for x (>= rows, K) and weights (J, K), J a multiple of OUT_BLOCK.

    Four rows and two outputs per block, one pass over k for the eight dot products (numba may reorder each sum,
    `reassoc`, the same way for all eight); a short last block repeats its last row, so every row's outputs come
    from the same instructions."""
    width = weights.shape[0]
    last = rows - 1
    for r0 in range(0, rows, ROW_BLOCK):
        xa, xb, xc, xd = x[r0], x[min(r0 + 1, last)], x[min(r0 + 2, last)], x[min(r0 + 3, last)]
        for j in range(0, width, OUT_BLOCK):
            wa, wb = weights[j], weights[j + 1]
            a0 = b0 = c0 = d0 = a1 = b1 = c1 = d1 = np.float32(0.0)
            for k in range(x.shape[1]):
                u, v = wa[k], wb[k]
                a0 += xa[k] * u
                b0 += xb[k] * u
                c0 += xc[k] * u
                d0 += xd[k] * u
                a1 += xa[k] * v
                b1 += xb[k] * v
                c1 += xc[k] * v
                d1 += xd[k] * v
            for q, (s, t) in enumerate(((a0, a1), (b0, b1), (c0, c1), (d0, d1))):
                if r0 + q < rows:
                    out[r0 + q, j] = s + bias[j]
                    out[r0 + q, j + 1] = t + bias[j + 1]


@_jit
def _sparse_first(x: np.ndarray, rows: int, columns: np.ndarray, bias: np.ndarray, out: np.ndarray) -> None:
    """out[:rows] = x[:rows] @ columns + bias for columns (K, J): the first layer, row by row over the row's nonzero
    inputs in input order (an observation row is mostly zeros: about 10 of the clone's 88 inputs), each output
    summed in that order, so a row's outputs depend on that row alone. The nonzero inputs are listed without a
    branch and the sums build in a work row of their own, then go to `out`: the same bits as summing in `out` at
    a test per input, in well under half the time (`benchmarks.learned`)."""
    width = columns.shape[1]
    h = np.empty(width, dtype=np.float32)
    nonzero = np.empty(x.shape[1], dtype=np.int64)
    for r in range(rows):
        count = 0
        for k in range(x.shape[1]):
            nonzero[count] = k
            count += x[r, k] != 0.0
        for j in range(width):
            h[j] = bias[j]
        for q in range(count):
            value = x[r, nonzero[q]]
            column = columns[nonzero[q]]
            for j in range(width):
                h[j] += value * column[j]
        for j in range(width):
            out[r, j] = h[j]


@_jit
def _activate(values: np.ndarray, activation: int) -> None:
    """Apply the activation in place: tanh as Eigen's float32 `ptanh` (a 13/6 rational on [-9, 9]), or ReLU."""
    if activation == RELU:
        for i in range(values.shape[0]):
            values[i] = max(values[i], np.float32(0.0))
    elif activation == TANH:
        for i in range(values.shape[0]):
            x = min(max(values[i], np.float32(-9.0)), np.float32(9.0))
            x2 = x * x
            p = np.float32(-2.76076847742355e-16) * x2 + np.float32(2.00018790482477e-13)
            p = p * x2 + np.float32(-8.60467152213735e-11)
            p = p * x2 + np.float32(5.12229709037114e-08)
            p = p * x2 + np.float32(1.48572235717979e-05)
            p = p * x2 + np.float32(6.37261928875436e-04)
            p = p * x2 + np.float32(4.89352455891786e-03)
            q = np.float32(1.19825839466702e-06) * x2 + np.float32(1.18534705686654e-04)
            q = q * x2 + np.float32(2.26843463243900e-03)
            q = q * x2 + np.float32(4.89352518554385e-03)
            values[i] = x * p / q


@_jit
def forward(inputs: np.ndarray, rows: int, weights: np.ndarray, biases: np.ndarray, layers: np.ndarray,
            buffers: np.ndarray) -> np.ndarray:
    """The network's outputs for inputs[:rows] (rows, input size) float32: a (rows, padded output width) view of
    `buffers` (2, >= rows x the widest layer) float32, valid until the next call."""
    x = inputs
    for layer in range(layers.shape[0]):
        offset, bias = layers[layer, OFFSET], layers[layer, BIAS]
        width, size = layers[layer, WIDTH], layers[layer, INPUTS]
        flat = buffers[layer % 2, :rows * width]
        out = flat.reshape(rows, width)
        if layer == 0:
            _sparse_first(x, rows, weights[offset:offset + width * size].reshape(size, width),
                          biases[bias:bias + width], out)
        else:
            _dense(x, rows, weights[offset:offset + width * size].reshape(width, size), biases[bias:bias + width],
                   out)
        _activate(flat, layers[layer, ACTIVATION])
        x = out
    return x


def new_buffers(network: Network, rows: int) -> np.ndarray:
    """Work space for `forward` over up to `rows` rows."""
    return np.zeros((2, rows * network.widest), dtype=np.float32)


HOLD = int(Primitive.HOLD)
N_PRIMITIVES = len(Primitive)


@_inline
def model_input(obs: np.ndarray, previous: np.ndarray, started: bool, with_previous: bool, hold_state: np.ndarray,
                with_flags: bool, with_tests: bool, ir_count: int, k: int, inputs: np.ndarray, row: int) -> None:
    """Rows row.. of `inputs`: each robot's observation, then (`with_previous`) the one-hot of its previous primitive,
    zeros before the episode's first decision, then (`with_flags`) the chain flags from its `hold_state` and its
    observation of ir_count IR values and k blobs per colour, then (`with_tests`) the leave tests
    (`LearnedPolicy._model_input`)."""
    size = obs.shape[1]
    for i in range(obs.shape[0]):
        for f in range(size):
            inputs[row + i, f] = obs[i, f]
        column = size
        if with_previous:
            for f in range(N_PRIMITIVES):
                inputs[row + i, column + f] = 0.0
            if started:
                inputs[row + i, column + previous[i]] = 1.0
            column += N_PRIMITIVES
        if not (with_flags or with_tests):
            continue
        own = _own_led(obs, i, ir_count, k)
        follow, ahead = ck._previous_led(own), ck._next_led(own)
        seen = own > 0 and ck._sees(obs, i, ir_count, k, follow)
        successor = ck._distance_to(obs, i, ir_count, k, ahead) < SUCCESSOR_DISTANCE
        if with_flags:
            inputs[row + i, column] = 1.0 if hold_state[i] == FINISHED_HOLD else 0.0
            inputs[row + i, column + 1] = 1.0 if seen and not successor else 0.0
            column += CHAIN_FLAGS
        if with_tests:
            bend = (ck._nearest(obs, i, ir_count, k, follow, 0) * ck._nearest(obs, i, ir_count, k, ahead, 0)
                    + ck._nearest(obs, i, ir_count, k, follow, 1) * ck._nearest(obs, i, ir_count, k, ahead, 1))
            inputs[row + i, column] = 1.0 if own > 0 and not seen else 0.0
            inputs[row + i, column + 1] = 1.0 if seen and successor and bend > COS_FOLDED else 0.0


@_inline
def _own_led(obs: np.ndarray, i: int, ir_count: int, k: int) -> int:
    """The LED robot i's observation says it shows (`ObservationLayout.led_of`)."""
    start = ir_count + ck.N_COLOURS * k * ck.BLOB_FIELDS
    own = 0
    for led in range(1, ck.N_LEDS):
        if obs[i, start + led] > obs[i, start + own]:
            own = led
    return own


@_inline
def update_hold_memory(obs: np.ndarray, choices: np.ndarray, ir_count: int, k: int, hold_state: np.ndarray) -> None:
    """hold_state (n,) after a decision: `policies.chain_flags.hold_memory` with the prey in reach as
    `prey_in_reach` sees it."""
    for i in range(choices.shape[0]):
        if choices[i] != HOLD:
            hold_state[i] = NOT_HOLDING
        elif hold_state[i] == NOT_HOLDING:
            near = ck._distance_to(obs, i, ir_count, k, ck.RED) < PREY_FINISH_DISTANCE
            hold_state[i] = FINISHED_HOLD if near else HOLDING


@_inline
def draw_uniforms(rng: np.ndarray, draws: np.ndarray) -> None:
    """draws (n,): the next uniforms of a xoshiro256** stream (4,), one per robot in robot order."""
    for i in range(draws.shape[0]):
        draws[i] = bk.uniform(rng)


@_inline
def choose_primitives(logits: np.ndarray, row: int, n_actions: int, deterministic: bool, min_probability: float,
                      draws: np.ndarray, probabilities: np.ndarray, choices: np.ndarray) -> None:
    """choices (n,) from logits rows row..: the likeliest primitive, or, with draws (n,) uniform in [0, 1), the one
    each robot's draw picks from the softmax with probabilities under `min_probability` dropped unless the
    likeliest (`LearnedPolicy._decide`). probabilities: (>= n_actions,) work space."""
    for i in range(choices.shape[0]):
        z = logits[row + i]
        best = 0
        for a in range(1, n_actions):
            if z[a] > z[best]:
                best = a
        if deterministic:
            choices[i] = best
            continue
        total = 0.0
        for a in range(n_actions):
            probabilities[a] = math.exp(z[a] - z[best])
            total += probabilities[a]
        likeliest = 1.0 / total
        kept = 0.0
        for a in range(n_actions):
            p = probabilities[a] / total
            probabilities[a] = p if p >= min_probability or p >= likeliest else 0.0
            kept += probabilities[a]
        draw = draws[i] * kept
        cumulative = 0.0
        chosen = 0
        for a in range(n_actions):
            cumulative += probabilities[a]
            if cumulative <= draw:
                chosen += 1
        choices[i] = min(chosen, n_actions - 1)


@_inline
def wheel_actions(means: np.ndarray, row: int, actions: np.ndarray) -> None:
    """actions (n, 6) float32: the mean actions of rows row.., clipped to [-1, 1] (SB3's `predict` on a Box)."""
    for i in range(actions.shape[0]):
        for f in range(actions.shape[1]):
            actions[i, f] = min(max(means[row + i, f], np.float32(-1.0)), np.float32(1.0))
