"""Shared-parameter PPO on chainenv (one policy for all robots), at the wheels or the behaviours action level.

    python -m training.train_ppo --robots 3 --distance 0.6 --total-steps 2000 --out runs/tiny
    python -m training.train_ppo --robots 10 --distance 0.6 1.2 --action-level behaviours --total-steps 2000000
    python -m training.train_ppo --robots 10 --distance 0.6 --action-level behaviours --engine compiled
    python -m training.train_ppo --resume models/clone_along_behaviours_10x1.8.zip --distance 1.8 \
        --action-level behaviours --previous-primitive --schema-params controller --explore along \
        --engine compiled --bc-coef 1 --bc-decay-steps 10000000 --critic-warmup-steps 2000000

Writes OUT/model.zip (loadable with `policies.learned.LearnedPolicy.load`), OUT/train_config.json,
OUT/checkpoints/, TensorBoard logs in OUT/tb/ (`charts/success_rate`, `charts/completion_time`,
`charts/episodic_return`, SB3's `rollout/` and `train/`) and, with --eval-trials, OUT/eval.json. An OUT that holds a
run is refused unless --resume (continue a model) or --overwrite (replace that run); Ctrl-C saves OUT/model.zip.
A --resume run trains with this run's hyperparameters (--n-steps, --learning-rate, ...), not the saved model's.
Fine-tuning a clone (--bc-coef, --bc-decay-steps, --critic-warmup-steps): `training.finetune`.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import zipfile
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import torch
from pettingzoo import ParallelEnv
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import CheckpointCallback
from stable_baselines3.common.vec_env import VecEnv, VecFrameStack, VecMonitor

import chainenv
from evaluation.engine import ENGINES
from policies.atomic import atomic_path, write_text_atomic
from policies.behaviour_wrapper import EXPLORE_MOTIONS, BehaviourActions
from policies.config_options import SHORT_USAGE, HelpFormatter, add_set_option, overrides_from
from policies.learned import ACTION_LEVELS, SCHEMA_PARAMS, LearnedPolicy, ModelCard, attach_card
from policies.protocol import steps_for
from training.callbacks import ChartsCallback, StopOnInterrupt, TqdmCallback
from training.engine_vec_env import EngineVecEnv
from training.finetune import FineTuneSchedule, RegularisedPPO, load_clone
from training.vec_env import ParallelVecEnv, PreviousPrimitive

EVAL_SEED_BASE = 1_000_000  # held-out evaluation seeds start here; training copies use seed .. seed + copies - 1


def _arg(help_text: str, default: Any, **extra: Any) -> Any:
    """A config field whose help text is kept in its metadata (read by the CLI)."""
    return field(default=default, metadata={"help": help_text, **extra})


@dataclass(frozen=True)
class TrainConfig:
    """One training run; every field is a command-line option (`--robots`, `--distance`, ...)."""

    robots: int = _arg("number of robots N", 10)
    distance: tuple[float, ...] = _arg("nest-prey distance D in metres; several = a curriculum, equal step shares",
                                       (0.6,), nargs="+")
    action_level: str = _arg("'wheels' (the env's Box(6) action) or 'behaviours' (Discrete(5) primitives)",
                             "wheels", choices=ACTION_LEVELS)
    decision_steps: int = _arg("behaviours: control steps each decision is held for (wheels: must be 1)", 1)
    engine: str = _arg("'env': the PettingZoo env copies (pymunk, the physics of record); 'compiled': the batched "
                       "compiled engine (training.engine_vec_env: the same spaces, rewards and conventions, its own "
                       "validated contact model, several times faster; docs/guide.md)", "env", choices=ENGINES)
    frame_stack: int = _arg("observations of the last K decisions stacked as the policy's input (SB3 "
                            "VecFrameStack); 1 = the current one only", 1)
    previous_primitive: bool = _arg("behaviours: the input ends with a one-hot of the robot's previous primitive "
                                    "(the controller's memory; the clones have it)", False)
    chain_flags: bool = _arg("behaviours, with --previous-primitive: then the finished and tail flags "
                             "(policies.chain_flags; the clones of --memory previous+flags have them)", False)
    leave_tests: bool = _arg("behaviours, with --previous-primitive: then the previous-lost and folded tests "
                             "(policies.chain_flags; the clones of --memory previous+flags+tests)", False)
    schema_params: str = _arg("behaviours: the primitives' schema parameters, 'primitives' (the PPO models') or "
                              "'controller' (the reference controller's, as its clones); not 'primitives' needs "
                              "--engine compiled", "primitives", choices=tuple(SCHEMA_PARAMS))
    explore: str = _arg("behaviours: how OUTWARD and HOMEWARD move, 'orbit' or 'along' (today's controller, as "
                        "its clone clone_along_*); 'along' needs --engine compiled", "orbit",
                        choices=EXPLORE_MOTIONS)
    reward: str = _arg("team reward scheme of the env", "sparse", choices=("sparse", "shaped"))
    total_steps: int = _arg("total timesteps: agent-decisions, one per robot and decision (a control step unless "
                            "--decision-steps > 1)", 1_000_000)
    seed: int = _arg("seed of PPO and the env copies (copy j gets seed + j)", 0)
    copies: int = _arg("env copies stepped together (slots = copies x robots)", 4)
    episode_time: float = _arg("training episode time limit, simulated seconds", 2000.0)
    n_steps: int = _arg("PPO rollout length per slot", 256)
    batch_size: int = _arg("PPO minibatch size", 256)
    n_epochs: int = _arg("PPO epochs per rollout", 10)
    learning_rate: float = _arg("Adam learning rate", 3e-4)
    gamma: float = _arg("discount per decision (the env's shaping_gamma is its decision_steps-th root)", 0.99)
    ent_coef: float = _arg("entropy bonus weight", 0.0)
    checkpoint_every: int = _arg("timesteps between checkpoints", 100_000)
    eval_trials: int = _arg("held-out trials (seeds from 1,000,000) of the final model on the last D", 0)
    eval_time: float = _arg("time limit of an evaluation trial, simulated seconds (paper: 10,000)", 10_000.0)
    torch_threads: int = _arg("torch CPU threads; 1 leaves the other cores to other runs (torch's default, one "
                              "per core in every process, oversubscribes them)", 1)
    out: Path = _arg("output folder", Path("runs/ppo"))
    resume: Path | None = _arg("checkpoint zip to continue from (its step count counts towards total-steps); "
                               "OUT may then hold a run already", None)
    bc_coef: float = _arg("fine-tuning: weight of the behaviour-cloning term KL(clone || policy) after each PPO "
                          "update (training.finetune); 0 = plain PPO", 0.0)
    bc_decay_steps: int = _arg("fine-tuning: the BC weight falls linearly to 0 over this many timesteps after the "
                               "critic warm-up; 0 = it stays --bc-coef", 0)
    bc_model: Path | None = _arg("fine-tuning: the clone the BC term pulls towards, frozen; default the --resume "
                                 "model", None)
    critic_warmup_steps: int = _arg("fine-tuning: the actor is frozen (only the critic learns) until the model has "
                                    "this many timesteps; a clone's critic was never trained", 0)
    overwrite: bool = _arg("replace the run OUT holds (its model, checkpoints, logs); without it, or --resume, an "
                           "OUT that holds a run is refused", False)
    progress: bool = _arg("show a progress bar", True)
    env_overrides: dict[str, Any] = field(default_factory=dict, metadata={
        "help": "chainenv config fields set with --set FIELD=VALUE (training and evaluation envs)", "cli": "set"})

    def env_fields(self, distance: float) -> dict[str, Any]:
        """The chainenv config fields of a training env at nest-prey distance `distance` (--set ones included)."""
        control_dt = self.env_overrides.get("control_dt", chainenv.ChainEnvConfig().control_dt)
        # the env shapes per control step; gamma is per decision, so the shaping discount is its k-th root
        return dict(self.env_overrides, n_robots=self.robots, prey_distance=distance, reward=self.reward,
                    shaping_gamma=self.gamma ** (1.0 / self.decision_steps),
                    max_cycles=steps_for(self.episode_time, control_dt))


OWNED_FIELDS = {"n_robots": "--robots", "prey_distance": "--distance", "reward": "--reward",
                "shaping_gamma": "--gamma", "max_cycles": "--episode-time"}
"""Config fields training sets through its own options (refused in --set)."""
RUN_OUTPUTS = ("model.zip", "train_config.json", "eval.json", "checkpoints", "tb")
"""What a run writes into OUT; --overwrite removes these (and nothing else)."""


class TrainError(RuntimeError):
    """The run cannot start: a --resume model that does not fit it."""


def env_factory(cfg: TrainConfig, distance: float) -> Callable[[], ParallelEnv]:
    """A function that builds one training env copy."""
    env_fields = cfg.env_fields(distance)

    def make() -> ParallelEnv:
        env = chainenv.parallel_env(**env_fields)
        return BehaviourActions(env, cfg.decision_steps) if cfg.action_level == "behaviours" else env

    return make


def make_vec_env(cfg: TrainConfig, distance: float) -> VecEnv:
    """The training VecEnv at nest-prey distance `distance`: `cfg.copies` envs on `cfg.engine`, under VecMonitor
    (then PreviousPrimitive with --previous-primitive, and the chain flags and leave tests when asked; VecFrameStack
    with --frame-stack > 1)."""
    if cfg.engine == "compiled":
        config = chainenv.make_config(**cfg.env_fields(distance))
        base: VecEnv = EngineVecEnv([config] * cfg.copies, cfg.action_level, cfg.decision_steps, cfg.schema_params,
                                    cfg.explore)
    else:
        base = ParallelVecEnv(env_factory(cfg, distance), cfg.copies)
    venv: VecEnv = VecMonitor(base)
    if cfg.previous_primitive:
        venv = PreviousPrimitive(venv, cfg.chain_flags, cfg.leave_tests)
    return VecFrameStack(venv, cfg.frame_stack) if cfg.frame_stack > 1 else venv


def train(cfg: TrainConfig) -> Path:
    """Run the whole training (every curriculum stage), save OUT/model.zip and return its path.

    A --resume model is checked before OUT is touched. Ctrl-C stops after the current step, saves the model reached
    so far to OUT/model.zip and raises `KeyboardInterrupt` (a second Ctrl-C interrupts at once, and saves too)."""
    torch.set_num_threads(cfg.torch_threads)
    venv = make_vec_env(cfg, cfg.distance[0])
    model = make_model(cfg, venv)
    if cfg.overwrite:
        _remove_run(cfg.out)
    write_text_atomic(cfg.out / "train_config.json", json.dumps(_jsonable(cfg), indent=2) + "\n")
    path = cfg.out / "model.zip"
    shares = [cfg.total_steps * (i + 1) // len(cfg.distance) for i in range(len(cfg.distance))]
    stop = StopOnInterrupt()
    unwatch = stop.watch()
    try:
        for stage, (distance, stage_end) in enumerate(zip(cfg.distance, shares)):
            if stop.requested:
                break
            if stage > 0:
                venv.close()
                venv = make_vec_env(cfg, distance)
                model.set_env(venv)
            remaining = stage_end - model.num_timesteps
            if remaining <= 0:
                continue
            callbacks = [stop, ChartsCallback(cfg.robots),
                         CheckpointCallback(max(cfg.checkpoint_every // venv.num_envs, 1),
                                            str(cfg.out / "checkpoints"), name_prefix="ppo")]
            if cfg.progress:
                callbacks.append(TqdmCallback(remaining))
            model.learn(remaining, callback=callbacks, tb_log_name="ppo", reset_num_timesteps=False)
        if stop.requested:
            raise KeyboardInterrupt
    except KeyboardInterrupt:
        save_model(model, path)
        print(f"interrupted at {model.num_timesteps} steps: model saved to {path}; continue with --resume {path} "
              f"--out {cfg.out}", file=sys.stderr)
        raise
    finally:
        unwatch()
        venv.close()
    save_model(model, path)
    if cfg.eval_trials:
        evaluate(cfg, path)
    return path


def save_model(model: PPO, path: Path) -> None:
    """Save atomically: an interrupted save leaves the earlier model.zip whole."""
    with atomic_path(path) as temporary:
        model.save(temporary)


def _remove_run(out: Path) -> None:
    """--overwrite: remove what an earlier run wrote into `out` (RUN_OUTPUTS), nothing else."""
    for name in RUN_OUTPUTS:
        target = out / name
        if target.is_dir():
            shutil.rmtree(target)
        elif target.exists():
            target.unlink()


def make_model(cfg: TrainConfig, venv: VecEnv) -> RegularisedPPO:
    """A new PPO model carrying its card, or the --resume model after checking it fits this run (TrainError),
    with this run's hyperparameters and fine-tuning schedule (`training.finetune`; plain PPO by default)."""
    card = ModelCard.for_layout(venv.get_attr("layout", indices=0)[0], cfg.action_level, cfg.decision_steps,
                                cfg.frame_stack, cfg.previous_primitive, cfg.schema_params, cfg.explore,
                                cfg.chain_flags, cfg.leave_tests)
    schedule = FineTuneSchedule(cfg.bc_coef, cfg.bc_decay_steps, cfg.critic_warmup_steps)
    bc_model = cfg.bc_model or cfg.resume
    clone = None
    if cfg.bc_coef > 0 and bc_model is not None:  # loaded first: loading a model reseeds torch with its seed
        _check_card(bc_model, card, "--bc-model" if cfg.bc_model else "--resume")
        clone = load_clone(bc_model)
    hyperparameters = dict(n_steps=cfg.n_steps, batch_size=cfg.batch_size, n_epochs=cfg.n_epochs,
                           learning_rate=cfg.learning_rate, gamma=cfg.gamma, ent_coef=cfg.ent_coef, seed=cfg.seed,
                           tensorboard_log=str(cfg.out / "tb"))
    if cfg.resume is not None:
        _check_card(cfg.resume, card, "--resume")
        model = RegularisedPPO.load(cfg.resume, env=venv, device="cpu", **hyperparameters)
    else:
        model = RegularisedPPO("MlpPolicy", venv, device="cpu", **hyperparameters)
        attach_card(model, card)
    return model.regularise(clone, schedule)


def _check_card(path: Path, card: ModelCard, option: str) -> None:
    """Refuse (TrainError) a model file that is unreadable or made for another run than `card`'s."""
    try:
        found = LearnedPolicy.load(path).card  # readable, and carries a card that fits its spaces
    except ValueError as error:
        raise TrainError(f"{option}: {error}") from error
    if found != card:
        raise TrainError(f"{option} {path}: made for {found}, this run is {card}")


def evaluate(cfg: TrainConfig, path: Path) -> dict[str, Any]:
    """The saved model on `eval_trials` held-out seeds at the last D, through `evaluation.run_trial`."""
    from evaluation import Setup, run_trial

    setup = Setup(cfg.robots, cfg.distance[-1])
    policy = LearnedPolicy.load(path)
    trials = [run_trial(policy, setup, seed=EVAL_SEED_BASE + i, time_limit=cfg.eval_time,
                        config_overrides=cfg.env_overrides) for i in range(cfg.eval_trials)]
    summary = {"setup": setup.label, "time_limit": cfg.eval_time, "config_overrides": cfg.env_overrides,
               "seeds": [t.seed for t in trials],
               "success": [t.success for t in trials], "completion_time": [t.completion_time for t in trials],
               "success_rate": sum(t.success for t in trials) / len(trials)}
    write_text_atomic(cfg.out / "eval.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _jsonable(cfg: TrainConfig) -> dict[str, Any]:
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items()}


def parse_args(argv: list[str] | None = None) -> TrainConfig:
    """The command line -> a TrainConfig; options and help come from the dataclass fields."""
    parser = argparse.ArgumentParser(prog="python -m training.train_ppo", description=__doc__.split("\n\n")[0],
                                     formatter_class=HelpFormatter, usage=SHORT_USAGE)
    for f in fields(TrainConfig):
        option = "--" + f.name.replace("_", "-")
        extra = {k: v for k, v in f.metadata.items() if k not in ("help", "cli")}
        if f.metadata.get("cli") == "set":
            add_set_option(parser, OWNED_FIELDS)
        elif f.type == "bool":
            parser.add_argument(option, action=argparse.BooleanOptionalAction, default=f.default,
                                help=f.metadata["help"])
        else:
            kind = {"int": int, "float": float, "tuple[float, ...]": float, "Path": Path, "Path | None": Path}.get(
                f.type, str)
            parser.add_argument(option, type=kind, default=f.default, help=f.metadata["help"], **extra)
    args = parser.parse_args(argv)
    values = {k: v for k, v in vars(args).items() if k != "config_set"}
    values["env_overrides"] = overrides_from(parser, args, OWNED_FIELDS)
    values["distance"] = tuple(values["distance"])
    for name in ("robots", "total_steps", "copies", "n_steps", "batch_size", "n_epochs", "checkpoint_every",
                 "decision_steps", "frame_stack", "torch_threads"):
        if values[name] < 1:
            parser.error(f"argument --{name.replace('_', '-')}: {values[name]} must be at least 1")
    if values["decision_steps"] != 1 and values["action_level"] != "behaviours":
        parser.error(f"argument --decision-steps: {values['decision_steps']} needs --action-level behaviours")
    _check_behaviour_options(parser, values)
    _check_fine_tuning(parser, values)
    try:
        for distance in values["distance"]:
            chainenv.make_config(**{**values["env_overrides"], "n_robots": values["robots"],
                                    "prey_distance": distance})
    except ValueError as error:
        parser.error(str(error))
    _check_run_folder(parser, values["out"], values["resume"], values["overwrite"])
    return TrainConfig(**values)


def _check_behaviour_options(parser: argparse.ArgumentParser, values: dict[str, Any]) -> None:
    """Refuse behaviours-level options on the wheels level, and primitives the env path does not run."""
    if values["previous_primitive"] and values["action_level"] != "behaviours":
        parser.error("argument --previous-primitive: needs --action-level behaviours")
    if values["previous_primitive"] and values["frame_stack"] != 1:
        parser.error("argument --previous-primitive: not with --frame-stack > 1 (a model reads its previous "
                     "primitive once, after the stacked observations)")
    for name in ("chain_flags", "leave_tests"):
        if values[name] and not values["previous_primitive"]:
            parser.error(f"argument --{name.replace('_', '-')}: needs --previous-primitive (the flags follow the "
                         "previous primitive in the input, as in the clones)")
    for name, default in (("schema_params", "primitives"), ("explore", "orbit")):
        if values[name] != default and (values["action_level"] != "behaviours" or values["engine"] != "compiled"):
            parser.error(f"argument --{name.replace('_', '-')}: {values[name]!r} needs --action-level behaviours "
                         "and --engine compiled (the env path's primitives are the PPO models')")


def _check_fine_tuning(parser: argparse.ArgumentParser, values: dict[str, Any]) -> None:
    """Refuse a negative or non-finite --bc-coef, negative step counts, and a BC term without a clone."""
    if not 0.0 <= values["bc_coef"] < float("inf"):
        parser.error(f"argument --bc-coef: {values['bc_coef']} must be a finite number >= 0")
    for name in ("bc_decay_steps", "critic_warmup_steps"):
        if values[name] < 0:
            parser.error(f"argument --{name.replace('_', '-')}: {values[name]} must be >= 0")
    if values["bc_coef"] > 0 and values["resume"] is None and values["bc_model"] is None:
        parser.error(f"argument --bc-coef: {values['bc_coef']} needs a clone to pull towards (--resume CLONE or "
                     "--bc-model CLONE)")
    if values["bc_model"] is not None:
        _check_model_file(parser, values["bc_model"], "--bc-model")


def _check_model_file(parser: argparse.ArgumentParser, path: Path, option: str) -> None:
    if not path.is_file():
        parser.error(f"argument {option}: no model file {path}")
    if not zipfile.is_zipfile(path):
        parser.error(f"argument {option}: {path} is not a zip file (SB3 saves models as .zip)")


def _check_run_folder(parser: argparse.ArgumentParser, out: Path, resume: Path | None, overwrite: bool) -> None:
    """Refuse, before any work, an OUT that holds a run (unless --resume or --overwrite) and a --resume that is
    not a model file."""
    if out.exists() and not out.is_dir():
        parser.error(f"argument --out: {out} is a file, not a folder")
    if resume is not None and overwrite:
        parser.error("argument --overwrite: not allowed with --resume (one continues a run, the other replaces it)")
    held = sorted(name for name in RUN_OUTPUTS if (out / name).exists())
    if held and resume is None and not overwrite:
        parser.error(f"argument --out: {out} already holds a run ({', '.join(held)}); pass --resume MODEL to "
                     "continue it, --overwrite to replace it, or another --out")
    if resume is not None:
        _check_model_file(parser, resume, "--resume")


def main(argv: list[str] | None = None) -> int:
    cfg = parse_args(argv)
    try:
        path = train(cfg)
    except TrainError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    print(f"model: {path}")
    if cfg.eval_trials:
        print(json.loads((cfg.out / "eval.json").read_text()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
