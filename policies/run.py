"""The main job: the reference controller on one setup, with a progress bar over simulated time; prints whether
and when a path formed and writes a picture of the final state (PNG) and an episode GIF.

    python -m policies.run                       # N = 10, D = 1.8, (0.125, 0.004), seed 0
    python -m policies.run --robots 5 --distance 0.6 --seed 3 --time-limit 2000 --png out/final.png
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import chainenv
from policies.controller import Behaviour, ChainController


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


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m policies.run", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--robots", "-n", type=int, default=10, help="number of robots N")
    parser.add_argument("--distance", "-d", type=float, default=1.8, help="nest-prey distance D in metres")
    parser.add_argument("--p-explore-to-chain", type=probability, default=0.125, help="P(e->c) per control step")
    parser.add_argument("--p-chain-to-explore", type=probability, default=0.004, help="P(c->e) per control step")
    parser.add_argument("--seed", type=int, default=0, help="env seed (world layout, ranges, noise)")
    parser.add_argument("--policy-seed", type=int, default=None, help="controller seed (default: the env seed)")
    parser.add_argument("--time-limit", type=float, default=10_000.0, help="simulated seconds before giving up")
    parser.add_argument("--png", type=Path, default=Path("out/final.png"), help="picture of the final state")
    parser.add_argument("--gif", default="out/episode.gif", help="episode GIF or MP4 ('' to skip)")
    parser.add_argument("--gif-every", type=float, default=4.0, help="simulated seconds between GIF frames")
    parser.add_argument("--gif-size", type=int, default=360, help="GIF frame side in pixels")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if not 0 < args.time_limit < math.inf:
        parser.error(f"argument --time-limit: {args.time_limit} must be a positive finite number of seconds")
    for name in ("seed", "policy_seed"):
        value = getattr(args, name)
        if value is not None and value < 0:
            parser.error(f"argument --{name.replace('_', '-')}: {value} must be >= 0")
    if args.gif_every <= 0:
        parser.error(f"argument --gif-every: {args.gif_every} must be > 0")
    return args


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


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        env = chainenv.parallel_env(n_robots=args.robots, prey_distance=args.distance,
                                    max_cycles=math.ceil(args.time_limit / 0.12))
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    controller = ChainController(args.p_explore_to_chain, args.p_chain_to_explore, layout=env.layout)
    policy_seed = args.seed if args.policy_seed is None else args.policy_seed
    frames: list[np.ndarray] = []
    frame_every = max(1, round(args.gif_every / env.config.control_dt)) if args.gif else 0
    print(f"N = {args.robots}, D = {args.distance} m, P(e->c) = {args.p_explore_to_chain}, "
          f"P(c->e) = {args.p_chain_to_explore}, seed = {args.seed}, policy seed = {policy_seed}")
    outcome = run_episode(env, controller, args.seed, policy_seed, frame_every, args.gif_size,
                          progress=not args.quiet, frames=frames)
    if outcome.success:
        print(f"success: a path formed at {outcome.completion_time:.1f} s and held for "
              f"{env.config.success_hold_time:g} s (robots {list(outcome.path_robots)})")
    else:
        first = "never" if outcome.first_path_time is None else f"first at {outcome.first_path_time:.1f} s"
        print(f"no success within {outcome.sim_time:.0f} s (a path existed: {first})")
    print("behaviours at the end: " + ", ".join(f"{k} {v}" for k, v in outcome.behaviour_counts.items()))
    from chainenv.render import render_frame, write_png, write_video

    final = render_frame(env.world_state, env.chain_analysis, behaviours=controller.behaviours)
    print(f"picture of the final state: {write_png(final, args.png)}")
    if frames:
        frames.append(render_frame(env.world_state, env.chain_analysis, size=args.gif_size,
                                   behaviours=controller.behaviours))
        print(f"episode GIF ({len(frames)} frames, one per {args.gif_every:g} s): {write_video(frames, args.gif)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
