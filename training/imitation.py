"""Behaviour cloning, then DAgger, of the reference controller at the behaviours level or the wheels level (issue 13).

    python -m training.imitation --out runs/clone_10x1.8 --setups 10x1.8 --memory previous
    python -m training.imitation --out runs/clone_wheels_10x1.8 --setups 10x1.8 --level wheels --memory none
    python -m training.imitation --out runs/generalist --setups 5x0.6 5x1.2 ... 20x3.0 --bc-seeds 1000  # across setups
    python -m training.imitation --out runs/clone_best_10x2.4 --setups 10x2.4 --pair 0.0625 0.0078125  # another pair
    python -m training.imitation ... --setup-pairs 20x1.8=0.125,0.00390625  # one setup's episodes by another pair

The clone is SB3's own `ActorCriticPolicy` (PPO's "MlpPolicy") trained on the negative log-likelihood of the
controller's primitive labels (`training.clone_data`), saved as a PPO zip with its model card, so that
`policies.learned.LearnedPolicy` loads it like the PPO models and `training.train_ppo --resume` can fine-tune it.
(The `imitation` package, 1.0.1, pins gymnasium ~= 0.29 and stable-baselines3 ~= 2.2.1, against this project's
gymnasium 1.x and SB3 2.9; and its DAgger expects an expert policy of the observation alone, where the controller's
labels need its memory synced to the learner's state every step.)

The likelihood loss keeps the clone's probabilities calibrated, which matters: the controller joins a chain at the
tail with probability P(e->c) per step and leaves it with P(c->e), so a clone run with sampled actions
(`deterministic=False`) can reproduce those rates, where its most likely action never joins.

Memory (`--memory`): 'none' (the observation alone), 'previous' (plus a one-hot of the robot's previous primitive:
the controller's behaviour and outward/homeward flag are what it did the step before), 'stack4' (the last four
observations, SB3's frame stack), or 'previous+flags' (the previous primitive and the chain flags of
`policies.chain_flags`: whether the robot's HOLD began at the prey, the controller's Finished, and the controller's
tail test), or 'previous+flags+tests' (those and the controller's two other leave tests: previous neighbour lost,
folded).

At the wheels level (`--level wheels`) the clone is the same policy with the env's own action space,
Box(-1, 1, (6,)), trained on the likelihood of the controller's own actions (wheel speeds and LED scores,
`Demonstrations.wheels`) under SB3's diagonal Gaussian: its mean is the least-squares fit, and it is run with the mean
(`deterministic=1`). Its memory is 'none' or 'stack4' (a wheels-level card reads no previous primitive); in DAgger it
drives the env with its actions and the controller labels from its own memory (`training.clone_data.record`). Its
agreement is the share of rows whose LED (the highest score) is the controller's, with the wheels' mean absolute error.

Across setups (`--setups`, several): every seed of every round runs on each setup, so one clone learns the
controller's decisions at every N and D it meets (the observation does not depend on N); the held-out agreement is
reported per setup too. `--focus-setups 10x2.4 ... --focus-seeds K` gives the named setups K more learner-driven
episodes a round (on the seeds after the round's others): where the clone falls short, more of its own states there.

Writes OUT/model.zip and OUT/imitation.json (the config, per-round data sizes, losses, held-out agreement, wall time).
With --agreement-only, measures OUT/model.zip's agreement on the held-out episodes again (OUT/agreement.json).
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import torch
from stable_baselines3 import PPO

import chainenv
from chainenv.layout import ACTION_LAYOUT, LED_NAMES
from evaluation.setups import Setup, parse_setup
from policies.atomic import write_text_atomic
from policies.behaviour_wrapper import Primitive
from policies.chain_flags import flag_inputs
from policies.paper_pair import PAPER_PAIR
from policies.learned import LearnedPolicy, ModelCard, attach_card, previous_one_hot
from training.clone_data import Demonstrations, record
from training.train_ppo import save_model

LEVELS = ("behaviours", "wheels")
"""--level: the primitives (Discrete(5)) or the env's own actions (Box(-1, 1, (6,)))"""
MEMORIES = {"none": (1, False, False, False), "previous": (1, True, False, False), "stack4": (4, False, False, False),
            "previous+flags": (1, True, True, False), "previous+flags+tests": (1, True, True, True)}
"""--memory -> (frame_stack, previous_primitive, chain_flags, leave_tests) of the model card"""
WHEELS_MEMORIES = tuple(memory for memory, (_, *extra) in MEMORIES.items() if not any(extra))
"""--memory at the wheels level: a wheels-level card reads no previous primitive, chain flags or leave tests"""


def _arg(help_text: str, default: Any) -> Any:
    return field(default=default, metadata={"help": help_text})


@dataclass(frozen=True)
class ImitationConfig:
    """One cloning run; every field but `out` is a command-line option (`--bc-seeds`, ...)."""

    out: Path
    setups: tuple[str, ...] = _arg("setups N x D the episodes run on, each seed on every one", ("10x1.8",))
    pair: tuple[float, ...] = _arg("the cloned controller's P(e->c) P(c->e) (default: the paper's pair)", PAPER_PAIR)
    setup_pairs: tuple[str, ...] = _arg("setups (of --setups) whose episodes the controller with another pair labels, "
                                        "each NxD=P(e->c),P(c->e)", ())
    level: str = _arg("the clone's action level: " + ", ".join(LEVELS), "behaviours")
    memory: str = _arg("what the clone remembers: " + ", ".join(MEMORIES), "previous")
    bc_seeds: tuple[int, ...] = _arg("env seeds of the controller-driven episodes, on each setup (evaluation uses "
                                     "0-49)",
                                     tuple(range(1000, 1006)))
    bc_time: float = _arg("seconds per controller-driven episode (an episode also ends at success)", 4000.0)
    dagger_rounds: int = _arg("DAgger rounds after behaviour cloning (0 = BC only)", 3)
    dagger_seeds: int = _arg("learner-driven episodes per round, on the seeds after the BC ones", 4)
    dagger_time: float = _arg("seconds per learner-driven episode", 2000.0)
    focus_setups: tuple[str, ...] = _arg("setups (of --setups) that get --focus-seeds more learner-driven episodes "
                                         "a round, where the clone needs more of its own states", ())
    focus_seeds: int = _arg("extra learner-driven episodes per round on each focus setup, on the seeds after the "
                            "round's others", 0)
    heldout_seeds: tuple[int, ...] = _arg("env seeds of the held-out episodes the agreement is measured on",
                                          (2000, 2001))
    heldout_time: float = _arg("seconds per held-out episode", 2000.0)
    every: int = _arg("keep every k-th control step of the recordings (neighbouring steps are alike)", 2)
    epochs: int = _arg("epochs over all the data after BC and after each DAgger round", 6)
    batch_size: int = _arg("minibatch size", 1024)
    learning_rate: float = _arg("Adam learning rate", 1e-3)
    net_arch: tuple[int, ...] = _arg("hidden layer sizes of the policy network", (256, 256))
    seed: int = _arg("seed of the network's initialisation and of the minibatch order", 0)


class _Spaces(gymnasium.Env):
    """The clone's spaces, to build SB3's policy with; never stepped."""

    def __init__(self, card: ModelCard) -> None:
        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (card.input_size,), dtype=np.float32)
        self.action_space = (gymnasium.spaces.Discrete(len(Primitive)) if card.action_level == "behaviours" else
                             gymnasium.spaces.Box(-1.0, 1.0, (ACTION_LAYOUT.size,), dtype=np.float32))


def make_model(card: ModelCard, net_arch: tuple[int, ...] = (256, 256), seed: int = 0) -> PPO:
    """An untrained PPO model carrying `card`, whose policy network the cloning trains: the card's action level
    decides its action space (the primitives, or the env's actions)."""
    model = PPO("MlpPolicy", _Spaces(card), policy_kwargs={"net_arch": list(net_arch)}, seed=seed, device="cpu")
    attach_card(model, card)
    return model


def features(data: Demonstrations, card: ModelCard, n_robots: int) -> np.ndarray:
    """(m, card.input_size) the model's input for each recorded row, as `LearnedPolicy` builds it when it acts:
    the last frame_stack observations of the robot (oldest first, zeros before its episode's first step), then the
    previous primitive's one-hot, then the chain flags and the leave tests. Rows are robot-steps with `n_robots`
    robots interleaved per step."""
    parts = []
    for back in reversed(range(card.frame_stack)):
        shifted = np.zeros_like(data.observations)
        rows = np.arange(back * n_robots, len(data))
        same = data.episode[rows] == data.episode[rows - back * n_robots]
        shifted[rows[same]] = data.observations[rows[same] - back * n_robots]
        parts.append(shifted)
    if card.previous_primitive:
        parts.append(previous_one_hot(data.previous))
    if card.chain_flags or card.leave_tests:
        parts.append(flag_inputs(data.observations, card.layout, data.hold_state, card.chain_flags, card.leave_tests))
    return np.concatenate(parts, axis=1)


def fit(model: PPO, inputs: np.ndarray, labels: np.ndarray, epochs: int, batch_size: int, learning_rate: float,
        seed: int) -> list[float]:
    """Minimise the policy's negative log-likelihood of `labels` (primitives (m,), or the controller's actions
    (m, 6) at the wheels level); returns the mean loss per epoch."""
    policy = model.policy
    optimiser = torch.optim.Adam(policy.parameters(), lr=learning_rate)
    generator = np.random.default_rng(seed)
    x = torch.as_tensor(inputs, dtype=torch.float32)
    y = torch.as_tensor(labels, dtype=torch.float32 if labels.ndim == 2 else torch.int64)
    losses = []
    policy.set_training_mode(True)
    for _ in range(epochs):
        order = torch.as_tensor(generator.permutation(len(y)))
        total = 0.0
        for start in range(0, len(y), batch_size):
            batch = order[start:start + batch_size]
            loss = -policy.get_distribution(x[batch]).log_prob(y[batch]).mean()
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            total += loss.item() * len(batch)
        losses.append(total / len(y))
    policy.set_training_mode(False)
    return losses


def _read(model: PPO, inputs: np.ndarray, read: Callable[[Any], torch.Tensor], chunk: int) -> np.ndarray:
    """read(the torch distribution) for each input row, `chunk` rows at a time: one forward pass over a round's
    millions of rows would hold every layer's activations at once (some 1 KB a row at 128 x 128)."""
    with torch.no_grad():
        parts = [read(model.policy.get_distribution(torch.as_tensor(inputs[start:start + chunk],
                                                                    dtype=torch.float32)).distribution).numpy()
                 for start in range(0, max(len(inputs), 1), chunk)]
    return np.concatenate(parts)


def probabilities(model: PPO, inputs: np.ndarray, chunk: int = 65_536) -> np.ndarray:
    """(m, primitives) a behaviours-level policy's probabilities for each input row."""
    return _read(model, inputs, lambda distribution: distribution.probs, chunk)


def mean_actions(model: PPO, inputs: np.ndarray, chunk: int = 65_536) -> np.ndarray:
    """(m, 6) a wheels-level policy's mean action for each input row (what it does run deterministically, before
    SB3's clipping to [-1, 1])."""
    return _read(model, inputs, lambda distribution: distribution.mean, chunk)


def agreement(model: PPO, inputs: np.ndarray, labels: np.ndarray, previous: np.ndarray) -> dict[str, Any]:
    """How often the clone's most likely primitive is the controller's label: on all rows, on the rows where the
    controller switched primitive (label != previous), per label and per switch (with the clone's mean probability
    of the switch: the controller joins a chain at its tail with P(e->c) per step, which no most-likely choice
    reproduces); plus the mean log-likelihood."""
    probs = probabilities(model, inputs)
    best = probs.argmax(axis=1)
    hit = best == labels
    switched = labels != previous
    switches = {}
    for before, after in sorted(set(zip(previous[switched].tolist(), labels[switched].tolist()))):
        rows = switched & (previous == before) & (labels == after)
        name = f"{Primitive(before).name if before >= 0 else 'START'}->{Primitive(after).name}"
        switches[name] = {"rows": int(rows.sum()), "agreement": float(hit[rows].mean()),
                          "mean_probability": float(probs[rows, after].mean())}
    return {"rows": int(len(labels)), "agreement": float(hit.mean()),
            "switch_rows": int(switched.sum()), "switch_agreement": float(hit[switched].mean()),
            "log_likelihood": float(np.log(probs[np.arange(len(labels)), labels] + 1e-12).mean()),
            "per_label": {p.name: float(hit[labels == p].mean()) for p in Primitive if (labels == p).any()},
            "per_switch": switches}


def wheels_agreement(model: PPO, inputs: np.ndarray, actions: np.ndarray) -> dict[str, Any]:
    """How close a wheels-level clone's mean action is to the controller's own `actions` (m, 6): how often its LED
    (the highest of its four scores) is the controller's, overall and per controller LED, the wheel speeds' mean
    absolute error (on the clipped means, as the clone acts), and the mean log-likelihood of the actions."""
    means = mean_actions(model, inputs)
    leds = ACTION_LAYOUT.led_scores
    own, chosen = actions[:, leds].argmax(axis=1), means[:, leds].argmax(axis=1)
    log_std = model.policy.log_std.detach().numpy()
    log_likelihood = (-0.5 * ((actions - means) / np.exp(log_std)) ** 2 - log_std - 0.5 * np.log(2 * np.pi)).sum(1)
    return {"rows": int(len(actions)), "agreement": float((own == chosen).mean()),
            "per_led": {LED_NAMES[led]: float((chosen[own == led] == led).mean()) for led in range(len(LED_NAMES))
                        if (own == led).any()},
            "wheel_mae": float(np.abs(np.clip(means[:, ACTION_LAYOUT.wheels], -1, 1)
                                      - actions[:, ACTION_LAYOUT.wheels]).mean()),
            "log_likelihood": float(log_likelihood.mean())}


Recording = list[tuple[Setup, Demonstrations]]
"""Demonstrations per setup: rows interleave the setup's N robots per step, so each part keeps its setup."""


def _record(setups: list[Setup], seeds: list[int], time_limit: float, pairs: dict[str, tuple[float, float]],
            learner: LearnedPolicy | None = None, every: int = 1) -> Recording:
    """`record` of the controller with each setup's pair (`pairs`, by label) on each setup with the same seeds,
    every `every`-th control step kept."""
    return [(setup, _thin(record(setup.n_robots, setup.prey_distance, seeds, time_limit, learner=learner,
                                 pair=pairs[setup.label]), every, setup.n_robots)) for setup in setups]


def _pairs(cfg: ImitationConfig) -> dict[str, tuple[float, float]]:
    """Setup label -> the pair of the controller that labels its episodes: its --setup-pairs entry, else --pair."""
    default = (cfg.pair[0], cfg.pair[1])
    return {setup.label: default for setup in _setups(cfg)} | parse_setup_pairs(cfg.setup_pairs)


def parse_setup_pairs(texts: tuple[str, ...]) -> dict[str, tuple[float, float]]:
    """--setup-pairs as setup label -> (P(e->c), P(c->e)); a ValueError names an entry that is not
    NxD=P(e->c),P(c->e) with two probabilities in (0, 1]."""
    pairs: dict[str, tuple[float, float]] = {}
    for text in texts:
        setup, _, values = text.partition("=")
        try:
            pe, pc = (float(value) for value in values.split(","))
        except ValueError:
            raise ValueError(f"{text!r} is not NxD=P(e->c),P(c->e)") from None
        if not (0 < pe <= 1 and 0 < pc <= 1):
            raise ValueError(f"{text!r}: probabilities must be in (0, 1]")
        pairs[parse_setup(setup).label] = (pe, pc)
    return pairs


def _thin(data: Demonstrations, every: int, n_robots: int) -> Demonstrations:
    step = np.arange(len(data)) // n_robots
    return data.subset(np.flatnonzero(step % every == 0))


def _join(parts: Recording, card: ModelCard) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(inputs, labels, previous primitives) of all parts, one after the other; the labels are the primitives, or
    the controller's actions for a wheels-level card."""
    label = "primitives" if card.action_level == "behaviours" else "wheels"
    return (np.concatenate([features(data, card, setup.n_robots) for setup, data in parts]),
            np.concatenate([getattr(data, label) for _, data in parts]),
            np.concatenate([data.previous for _, data in parts]))


def _agreement(model: PPO, parts: Recording, card: ModelCard) -> dict[str, Any]:
    """`agreement` (behaviours) or `wheels_agreement` of the parts' rows."""
    inputs, labels, previous = _join(parts, card)
    return agreement(model, inputs, labels, previous) if card.action_level == "behaviours" else \
        wheels_agreement(model, inputs, labels)


def _agreements(model: PPO, parts: Recording, card: ModelCard) -> dict[str, Any]:
    """`_agreement` over all parts, and per setup when there are several."""
    result = _agreement(model, parts, card)
    if len(parts) > 1:
        result["per_setup"] = {setup.label: _agreement(model, [(setup, data)], card) for setup, data in parts}
    return result


def train(cfg: ImitationConfig) -> Path:
    """BC on controller-driven episodes, then `dagger_rounds` rounds of learner-driven episodes labelled by the
    controller, training on all data gathered so far after each; saves OUT/model.zip and OUT/imitation.json."""
    started = time.time()
    torch.set_num_threads(1)
    setups = _setups(cfg)
    frame_stack, previous_primitive, flags, tests = MEMORIES[cfg.memory]
    layout = chainenv.parallel_env(n_robots=setups[0].n_robots, prey_distance=setups[0].prey_distance).layout
    primitives = {"schema_params": "controller", "explore": "along"} if cfg.level == "behaviours" else {}
    card = ModelCard.for_layout(layout, cfg.level, frame_stack=frame_stack, previous_primitive=previous_primitive,
                                chain_flags=flags, leave_tests=tests, **primitives)
    model = make_model(card, cfg.net_arch, cfg.seed)
    cfg.out.mkdir(parents=True, exist_ok=True)
    path = cfg.out / "model.zip"
    pairs = _pairs(cfg)
    heldout = _record(setups, list(cfg.heldout_seeds), cfg.heldout_time, pairs)
    data = _record(setups, list(cfg.bc_seeds), cfg.bc_time, pairs, every=cfg.every)
    log: dict[str, Any] = {"config": _jsonable(cfg), "card": asdict(card), "rounds": []}
    next_seed = max(cfg.bc_seeds) + 1
    for round_index in range(cfg.dagger_rounds + 1):
        if round_index:
            learner = LearnedPolicy(model, card, deterministic=cfg.level == "wheels")
            seeds = list(range(next_seed, next_seed + cfg.dagger_seeds))
            next_seed += cfg.dagger_seeds
            focus_seeds = list(range(next_seed, next_seed + cfg.focus_seeds))
            next_seed += cfg.focus_seeds
            driven = _record(setups, seeds, cfg.dagger_time, pairs, learner=learner)
            if focus_seeds:
                driven += _record(_setups(cfg, cfg.focus_setups), focus_seeds, cfg.dagger_time, pairs,
                                  learner=learner)
            learner_heldout = _agreement(model, driven, card)
            data += [(setup, _thin(part, cfg.every, setup.n_robots)) for setup, part in driven]
        inputs, labels, _ = _join(data, card)
        losses = fit(model, inputs, labels, cfg.epochs, cfg.batch_size, cfg.learning_rate, cfg.seed + round_index)
        entry = {"round": round_index, "rows": len(labels), "agent_steps_recorded": len(labels) * cfg.every,
                 "losses": losses, "heldout": _agreements(model, heldout, card), "wall_s": time.time() - started}
        if round_index:  # the learner's own states of this round, labelled, before it trained on them
            entry["learner_states_before_training"] = learner_heldout
            entry["learner_seeds"] = {"every_setup": seeds, "focus_setups": focus_seeds}
        log["rounds"].append(entry)
        print(json.dumps({k: v for k, v in entry.items() if k not in ("losses", "heldout")}
                         | {"heldout_agreement": entry["heldout"]["agreement"]}), flush=True)
        save_model(model, path)
    log["wall_s"] = time.time() - started
    write_text_atomic(cfg.out / "imitation.json", json.dumps(log, indent=2) + "\n")
    return path


def _setups(cfg: ImitationConfig, texts: tuple[str, ...] | None = None) -> list[Setup]:
    """The config's setups (or `texts`), parsed."""
    return [parse_setup(text) for text in (cfg.setups if texts is None else texts)]


def _jsonable(cfg: ImitationConfig) -> dict[str, Any]:
    return {k: str(v) if isinstance(v, Path) else v for k, v in asdict(cfg).items()}


def parse_args(argv: list[str] | None = None) -> tuple[ImitationConfig, bool]:
    """The run's config, and whether only its held-out agreement is wanted (--agreement-only)."""
    parser = argparse.ArgumentParser(prog="python -m training.imitation", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    defaults = ImitationConfig(out=Path("runs/clone"))
    parser.add_argument("--out", type=Path, required=True, help="run folder (model.zip, imitation.json)")
    parser.add_argument("--agreement-only", action="store_true", help="measure OUT/model.zip's held-out agreement "
                        "again instead of training")
    for f in fields(ImitationConfig):
        if f.name == "out":
            continue
        value, option = getattr(defaults, f.name), "--" + f.name.replace("_", "-")
        if isinstance(value, tuple):
            parser.add_argument(option, type=type(value[0]) if value else str, nargs="+", default=value,
                                help=f.metadata["help"])
        else:
            parser.add_argument(option, type=type(value), default=value, help=f.metadata["help"],
                                choices={"memory": tuple(MEMORIES), "level": LEVELS}.get(f.name))
    args = vars(parser.parse_args(argv))
    agreement_only = args.pop("agreement_only")
    args = {name: tuple(value) if isinstance(value, list) else value for name, value in args.items()}
    for text in args["setups"]:
        try:
            parse_setup(text)
        except ValueError as error:
            parser.error(f"argument --setups: {error}")
    strays = [text for text in args["focus_setups"] if text not in args["setups"]]
    if strays:
        parser.error(f"argument --focus-setups: {' '.join(strays)} not among --setups")
    if args["level"] == "wheels" and args["memory"] not in WHEELS_MEMORIES:
        parser.error(f"argument --memory: a wheels-level clone remembers {' or '.join(WHEELS_MEMORIES)} (its card "
                     f"reads no previous primitive or chain flags), got {args['memory']}")
    if bool(args["focus_setups"]) != bool(args["focus_seeds"]):
        parser.error("arguments --focus-setups and --focus-seeds: give both or neither")
    if len(args["pair"]) != 2 or not all(0 < p <= 1 for p in args["pair"]):
        parser.error(f"argument --pair: give two probabilities P(e->c) P(c->e) in (0, 1], got {args['pair']}")
    try:
        own = parse_setup_pairs(args["setup_pairs"])
    except ValueError as error:
        parser.error(f"argument --setup-pairs: {error}")
    strays = sorted(set(own) - {parse_setup(text).label for text in args["setups"]})
    if strays:
        parser.error(f"argument --setup-pairs: {' '.join(strays)} not among --setups")
    for name, value in args.items():
        smallest = 0 if name in ("dagger_rounds", "focus_seeds") else 1e-12  # seeds: anything; other numbers: sizes
        if isinstance(value, (int, float)) and name != "seed" and value < smallest:
            parser.error(f"argument --{name.replace('_', '-')}: must be {'>= 0' if smallest == 0 else 'positive'}, "
                         f"got {value}")
    return ImitationConfig(**args), agreement_only


def heldout_agreement(cfg: ImitationConfig) -> dict[str, Any]:
    """`agreement` of the run's saved OUT/model.zip on its held-out episodes (controller-driven); writes
    OUT/agreement.json."""
    policy = LearnedPolicy.load(cfg.out / "model.zip")
    result = _agreements(policy.model, _record(_setups(cfg), list(cfg.heldout_seeds), cfg.heldout_time, _pairs(cfg)),
                         policy.card)
    write_text_atomic(cfg.out / "agreement.json", json.dumps(result, indent=2) + "\n")
    return result


def main(argv: list[str] | None = None) -> int:
    cfg, agreement_only = parse_args(argv)
    if agreement_only:
        print(json.dumps(heldout_agreement(cfg), indent=2))
    else:
        train(cfg)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
