"""Learned models on the compiled engine: `--engine compiled` with a `policies.learned.from_file` spec.

    results = run_compiled([EngineTrial(Setup(10, 1.8), seed, learned=spec) for seed in range(50)])

A learned trial is an `EngineTrial` whose `learned` is the model's spec (`trial_of` builds it from a sweep cell);
`run_compiled` runs each group of one N, config and model in a `LearnedRunner`: the engine's slots, refill and
results (`evaluation.engine.SlotRunner`), the model's actor as compiled float32 arrays (`policies.learned_kernels`)
and, at the behaviours level, the primitives in compiled code (`policies.behaviour_kernels`), all stepped by
`engine_kernels.run_learned` with one forward pass per control step over every robot of every running trial.

A trial draws from its own streams, seeded from its policy seed as `LearnedPolicy.reset` seeds its own: the
primitives' (`EXECUTOR_SEED_STREAM`: circle signs, search turns) and the sampled primitives'
(`SAMPLING_SEED_STREAM`); with the forward pass's batch invariance, its result depends on its setup, seeds and
model only, never on its batch. The spec must pin the model file (`digest=sha256-...`): the stored key then names
the model's bytes, and the engine is in its code version (`engine_version`).

What differs from the env path (`run_trial` with the same spec): the physics, the sensor noise and the policy's
draws (the engine's own, as for the reference controller) and the forward pass's last bits
(`policies.learned_kernels`): the same policy, results that agree in distribution, not trial by trial. Models with
a frame stack and sampled wheel actions are refused. torch and SB3 (the `train` extra) only read the model file,
once per model and process; the trials run without them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import chainenv
from chainenv.batch import stream_state
from chainenv.sensors import layout_for
from evaluation import engine_kernels as ek
from evaluation.engine import EngineTrial, SlotRunner
from evaluation.policies import PolicySpec, make_policy
from policies.behaviour_kernels import executor_constants, executor_memory, executor_work, forget
from policies.behaviour_wrapper import EXECUTOR_SEED_STREAM
from policies.chain_flags import NOT_HOLDING
from policies.learned import SAMPLING_SEED_STREAM, SCHEMA_PARAMS, LearnedPolicy, file_digest
from policies.learned_kernels import Network, network_of, new_buffers

LEARNED_POLICY = "policies.learned.from_file"
"""The spec name of a learned model (`policies.learned.from_file`), the policy the compiled engine runs besides the
reference controller."""
_LOADED: dict[tuple[str, str], tuple[LearnedPolicy, Network]] = {}  # by (spec params, the file's full digest)


def load(spec: PolicySpec) -> tuple[LearnedPolicy, Network]:
    """The model a learned spec names (built by its factory, which checks the file's digest and the options) and
    its actor as a `Network`; read once per file content and process. Refuses, with a ValueError naming the spec, a
    spec without a digest, a missing or unreadable file, or a model the engine cannot run."""
    label = spec.label
    if spec.name != LEARNED_POLICY:
        raise ValueError(f"policy {label} is not a learned model ({LEARNED_POLICY})")
    path = Path(str(spec.params.get("path", "")))
    if not spec.params.get("digest"):
        pin = file_digest(path)[:19] if path.is_file() else "sha256-<12 or more hex digits of the file's SHA-256>"
        raise ValueError(f"policy {label}: engine 'compiled' keys a learned model's trials by the model file's "
                         f"digest; add digest={pin} to the spec")
    try:
        key = (spec.params_json, file_digest(path))
        if key not in _LOADED:
            policy = make_policy(spec, seed=None)
            _LOADED[key] = (policy, network_of(policy.model))
    except ImportError as error:
        raise ValueError(f"policy {label}: reading a learned model needs the `train` extra (torch, "
                         f"stable-baselines3): {error}") from None
    except (OSError, ValueError, TypeError) as error:
        raise ValueError(f"policy {label}: {error}") from None
    policy, network = _LOADED[key]
    card = policy.card
    if card.frame_stack != 1 or (card.action_level == "wheels" and not policy.deterministic):
        raise ValueError(f"policy {label}: engine 'compiled' runs models without a frame stack (this one: "
                         f"{card.frame_stack}) and samples behaviours-level models only (this one: "
                         f"{card.action_level}, deterministic={policy.deterministic}); use --engine env for it")
    return policy, network


def check_fits(spec: PolicySpec, config: chainenv.ChainEnvConfig) -> None:
    """Refuse, naming both, a model whose observation layout is not the config's."""
    card = load(spec)[0].card
    layout = layout_for(config)
    if card.layout != layout:
        raise ValueError(f"policy {spec.label} was trained for observations of {card.layout.size} values "
                         f"(ir_count={card.ir_count}, blobs_per_colour={card.blobs_per_colour}), this setup's have "
                         f"{layout.size} (ir_count={config.ir_count}, blobs_per_colour={config.blobs_per_colour})")


class LearnedRunner(SlotRunner):
    """Slots of one learned model: its network's arrays, per slot its decisions, draw streams, the chain flags'
    hold memory and the primitives' memory."""

    reports_behaviours = False  # a learned policy reports no behaviours (as on the env path)

    def __init__(self, config: chainenv.ChainEnvConfig, spec: PolicySpec, size: int, steps_per_call: int) -> None:
        super().__init__(config, size, steps_per_call)
        policy, network = load(spec)
        check_fits(spec, config)
        card = policy.card
        n = config.n_robots
        layout = self.world.layout
        settings = np.array([card.action_level == "behaviours", policy.deterministic, policy.min_probability,
                             card.decision_steps, card.previous_primitive, network.outputs, card.chain_flags,
                             card.ir_count, card.blobs_per_colour, card.leave_tests], dtype=np.float64)
        self.net = (network.weights, network.biases, network.layers,
                    np.zeros((size * n, network.input_size), dtype=np.float32), new_buffers(network, size * n))
        self.decide = (settings, np.zeros((size, n), dtype=np.int64), np.zeros((size, n, 6), dtype=np.float32),
                       np.zeros((size, 4), dtype=np.uint64), np.zeros(size, dtype=np.int64),
                       np.zeros((size, n), dtype=np.int8))
        self.memory = executor_memory(size, n)
        constants = executor_constants(SCHEMA_PARAMS[card.schema_params], card.explore)
        self.fixed = (layout.front_ir, layout.ir_directions, constants)
        self.work = (*executor_work(n), np.zeros((n, 2)), np.zeros(0, dtype=np.int64), np.zeros(n),
                     np.zeros(network.outputs))

    def _start(self, b: int, trial: EngineTrial) -> dict[int, float]:
        """Lay out slot b for `trial`; seed its primitives' and its sampling streams from the policy seed and reset
        the primitives' memory (`LearnedPolicy.reset`); returns the sample steps."""
        sample_steps = self._lay_out(b, trial)
        seed = trial.resolved_policy_seed
        self.memory[5][b] = stream_state(seed, EXECUTOR_SEED_STREAM)
        forget(self.memory, b)
        _, choices, actions, streams, _, hold_states = self.decide
        streams[b] = stream_state(seed, SAMPLING_SEED_STREAM)
        choices[b] = 0
        hold_states[b] = NOT_HOLDING
        actions[b] = 0.0
        w = self.world
        ek.begin_learned(w.arrays, b, w.params, w.ir_offsets, w.high, w.obs, w.sense, self.meas, self.work[4])
        return sample_steps

    def _advance(self) -> None:
        w = self.world
        ek.run_learned(w.arrays, w.params, w.ir_offsets, w.high, w.obs, w.sense, w.physics, self.meas, self.status,
                       self.max_steps, self.steps_per_call, self.net, self.decide, self.memory, self.fixed, self.work)
