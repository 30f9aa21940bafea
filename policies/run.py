"""The main job: the reference controller on one setup, with a progress bar over simulated time; prints whether
and when a path formed and writes a picture of the final state (PNG) and an episode GIF.

    python -m policies.run                       # N = 10, D = 1.8, the paper's pair (2^-3, 2^-8), seed 0
    python -m policies.run --robots 5 --distance 0.6 --seed 3 --time-limit 2000 --png out/final.png
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import chainenv
from policies.atomic import atomic_path
from policies.config_options import SHORT_USAGE, HelpFormatter, add_set_option, overrides_from
from policies.controller import Behaviour, ChainController
from policies.paper_pair import PAPER_PAIR
from policies.protocol import default_policy_seed, steps_for


@dataclass(frozen=True)
class EpisodeOutcome:
    """What one episode of the main job gave."""

    success: bool
    completion_time: float | None  # seconds: when the path that held was first established
    first_path_time: float | None  # seconds: when any path first existed
    path_robots: tuple[int, ...] | None
    sim_time: float
    behaviour_counts: dict[str, int]


def probability(text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= 1.0 or math.isnan(value):
        raise argparse.ArgumentTypeError(f"{text} is not a probability in [0, 1]")
    return value


OWNED_FIELDS = {"n_robots": "--robots", "prey_distance": "--distance", "max_cycles": "--time-limit"}
"""Config fields this command sets through its own options (refused in --set)."""
VIDEO_SUFFIXES = (".gif", ".mp4")  # what chainenv.render.write_video writes
PNG_SUFFIX = ".png"
GIF_SIZES = (16, 4096)  # smallest and largest GIF frame side in pixels


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m policies.run", description=__doc__.split("\n\n")[0],
                                     formatter_class=HelpFormatter, usage=SHORT_USAGE)
    parser.add_argument("--robots", "-n", type=int, default=10, help="number of robots N")
    parser.add_argument("--distance", "-d", type=float, default=1.8, help="nest-prey distance D in metres")
    parser.add_argument("--p-explore-to-chain", type=probability, default=PAPER_PAIR[0],
                        help="P(e->c) per control step (the paper's 2^-3)")
    parser.add_argument("--p-chain-to-explore", type=probability, default=PAPER_PAIR[1],
                        help="P(c->e) per control step (the paper's 2^-8, printed there as 0.004)")
    parser.add_argument("--seed", type=int, default=0, help="env seed (world layout, ranges, noise)")
    parser.add_argument("--policy-seed", type=int, default=None,
                        help="controller seed (None: derived from the env seed, as every evaluation trial does)")
    parser.add_argument("--time-limit", type=float, default=10_000.0, help="simulated seconds before giving up")
    parser.add_argument("--png", default="out/final.png", help="picture of the final state, .png ('' to skip)")
    parser.add_argument("--gif", default="out/episode.gif", help="episode GIF or MP4 ('' to skip)")
    parser.add_argument("--gif-every", type=float, default=4.0, help="simulated seconds between GIF frames")
    parser.add_argument("--gif-size", type=int, default=360, help="GIF frame side in pixels")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    add_set_option(parser, OWNED_FIELDS)
    args = parser.parse_args(argv)
    if not 0 < args.time_limit < math.inf:
        parser.error(f"argument --time-limit: {args.time_limit} must be a positive finite number of seconds")
    for name in ("seed", "policy_seed"):
        value = getattr(args, name)
        if value is not None and value < 0:
            parser.error(f"argument --{name.replace('_', '-')}: {value} must be >= 0")
    if args.gif_every <= 0:
        parser.error(f"argument --gif-every: {args.gif_every} must be > 0")
    args.overrides = overrides_from(parser, args, OWNED_FIELDS)
    _check_outputs(parser, args)
    return args


def _check_outputs(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse, before the episode, every output the end of the run could not write."""
    if args.gif and not GIF_SIZES[0] <= args.gif_size <= GIF_SIZES[1]:
        parser.error(f"argument --gif-size: {args.gif_size} must lie in {GIF_SIZES[0]}..{GIF_SIZES[1]} pixels")
    if args.png and Path(args.png).suffix.lower() != PNG_SUFFIX:
        parser.error(f"argument --png: {args.png!r} must end in {PNG_SUFFIX} (the picture is written as PNG)")
    if args.gif and Path(args.gif).suffix.lower() not in VIDEO_SUFFIXES:
        parser.error(f"argument --gif: {args.gif!r} must end in {' or '.join(VIDEO_SUFFIXES)}")
    for option, path in (("--png", args.png), ("--gif", args.gif)):
        if not path:
            continue
        suffix = Path(path).suffix.lower()
        what, modules = (("imageio and imageio-ffmpeg", ("imageio.v2", "imageio_ffmpeg")) if suffix == ".mp4"
                         else ("Pillow", ("PIL.Image",)))
        try:
            for module in modules:
                importlib.import_module(module)
        except ImportError:
            parser.error(f"argument {option}: writing {path!r} needs {what}, which is not installed: "
                         "pip install 'chainenv[render]' (or pass '' to skip that output)")
    for option, path in (("--png", args.png), ("--gif", args.gif)):
        if path and (Path(path).is_dir() or not _writable_folder(Path(path).parent)):
            parser.error(f"argument {option}: cannot write {path!r} (a folder, or its folder is not writable)")


def _writable_folder(folder: Path) -> bool:
    """Whether files can be made in `folder`, or in the nearest existing folder above it (where it would be made)."""
    while not folder.exists():
        folder = folder.parent
    return folder.is_dir() and os.access(folder, os.W_OK | os.X_OK)


def run_episode(env: chainenv.ChainEnv, controller: ChainController, seed: int, policy_seed: int,
                frame_every: int = 0, frame_size: int = 360, progress: bool = True,
                frames: list[np.ndarray] | None = None) -> EpisodeOutcome:
    """Run one episode to success or truncation; every `frame_every` steps append a frame to `frames`."""
    from tqdm import tqdm

    from chainenv.render import render_frame

    obs, infos = env.reset(seed=seed)
    controller.reset(env.agents, seed=policy_seed)
    dt = env.config.control_dt
    bar = tqdm(total=round(env.config.max_cycles * dt), unit="sim s", disable=not progress, leave=False,
               mininterval=1.0)
    step = 0
    terminated = {}
    while env.agents:
        obs, _, terminated, _, infos = env.step(controller.act(obs))
        step += 1
        if step % round(1 / dt) == 0:
            bar.update(1)
        if frames is not None and frame_every and step % frame_every == 0:
            frames.append(render_frame(env.world_state, env.chain_analysis, size=frame_size,
                                       behaviours=controller.behaviours))
    bar.close()
    info = infos[env.possible_agents[0]]
    counts = np.bincount(controller.behaviours, minlength=len(Behaviour))
    return EpisodeOutcome(success=bool(terminated.get(env.possible_agents[0], False)),
                          completion_time=chainenv.reached(info["completion_time"]),
                          first_path_time=chainenv.reached(info["first_path_time"]),
                          path_robots=chainenv.path_of(info["path_robots"]), sim_time=info["time"],
                          behaviour_counts={b.name.lower(): int(counts[b]) for b in Behaviour})


def _write_whole(path: str, write: Callable[[Path], object]) -> None:
    """`write(temporary)`, then the temporary file becomes `path`; an OSError names `path`."""
    try:
        with atomic_path(path) as temporary:
            write(temporary)
    except OSError as error:
        raise OSError(error.errno, error.strerror or str(error), path) from error


def trial_description(args: argparse.Namespace, policy_seed: int) -> str:
    """The stored trial this run reproduces, and the sweep that stores it."""
    setup = f"{args.robots}x{args.distance:g}"
    pair = f"p_explore_to_chain={args.p_explore_to_chain!r},p_chain_to_explore={args.p_chain_to_explore!r}"
    sets = "".join(f" --set {k}={v}" for k, v in sorted(args.overrides.items()))
    derived = default_policy_seed(args.seed)
    seed_note = "" if policy_seed == derived else f" (given; a stored trial of seed {args.seed} uses {derived})"
    return (f"trial: reference({pair}) on {setup}, seed {args.seed}, policy seed {policy_seed}{seed_note}, "
            f"time limit {args.time_limit:g} s, config overrides {json.dumps(args.overrides, sort_keys=True)}\n"
            f"the same trial in a results DB: python -m evaluation sweep --policies reference:{pair} --setups {setup} "
            f"--seeds {args.seed} --time-limit {args.time_limit:g}{sets} --workers 1 --db results.db")


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        config = chainenv.make_config(n_robots=args.robots, prey_distance=args.distance, **args.overrides)
        env = chainenv.parallel_env(config.replace(max_cycles=steps_for(args.time_limit, config.control_dt)))
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    controller = ChainController(args.p_explore_to_chain, args.p_chain_to_explore, layout=env.layout)
    policy_seed = default_policy_seed(args.seed) if args.policy_seed is None else args.policy_seed
    frames: list[np.ndarray] = []
    frame_every = max(1, round(args.gif_every / env.config.control_dt)) if args.gif else 0
    print(trial_description(args, policy_seed))
    outcome = run_episode(env, controller, args.seed, policy_seed, frame_every, args.gif_size,
                          progress=not args.quiet, frames=frames)
    if outcome.success:
        print(f"success: a path formed at {outcome.completion_time:.1f} s and held for "
              f"{env.config.success_hold_time:g} s (robots {list(outcome.path_robots)})")
    else:
        first = "never" if outcome.first_path_time is None else f"first at {outcome.first_path_time:.1f} s"
        print(f"no success within {outcome.sim_time:.0f} s (a path existed: {first})")
    print("behaviours at the end: " + ", ".join(f"{k} {v}" for k, v in outcome.behaviour_counts.items()))
    try:
        write_outputs(args, env, controller, frames)
    except OSError as error:  # a full disk, a folder made read-only meanwhile: the earlier files are intact
        print(f"error: cannot write {error.filename}: {error.strerror}; the earlier file is left as it was",
              file=sys.stderr)
        return 1
    return 0


def write_outputs(args: argparse.Namespace, env: chainenv.ChainEnv, controller: ChainController,
                  frames: list[np.ndarray]) -> None:
    """The final picture and the episode video, each written whole or not at all."""
    from chainenv.render import render_frame, write_png, write_video

    if args.png:
        final = render_frame(env.world_state, env.chain_analysis, behaviours=controller.behaviours)
        _write_whole(args.png, lambda temporary: write_png(final, temporary))
        print(f"picture of the final state: {args.png}")
    if frames:
        frames.append(render_frame(env.world_state, env.chain_analysis, size=args.gif_size,
                                   behaviours=controller.behaviours))
        _write_whole(args.gif, lambda temporary: write_video(frames, temporary))
        print(f"episode {Path(args.gif).suffix[1:].upper()} ({len(frames)} frames, one per {args.gif_every:g} s): "
              f"{args.gif}")


if __name__ == "__main__":
    sys.exit(main())
