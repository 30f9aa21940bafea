"""Training curves from the TensorBoard logs of `training.train_ppo` runs: one CSV and one PNG.

    python -m training.curves runs/ppo_behaviours_10x0.6 runs/ppo_wheels_10x0.6 --out results/learning/curves
    python -m training.curves runs/finetune_10x1.8 --fine-tuning --out results/learning/finetune/curves

Reads each run's `charts/success_rate` and `charts/episodic_return` (one point per rollout, over the episodes
that ended in it; with --fine-tuning also `charts/completion_time` and `train/kl_to_clone`, `training.finetune`)
and plots them against agent-steps, one line per run; writes OUT.csv (run, tag, step, value) and OUT.png.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator  # noqa: E402

TAGS = {"charts/success_rate": "success rate (training episodes)", "charts/episodic_return": "episode return"}
FINE_TUNING_TAGS = {"charts/completion_time": "completion time (s, training episodes)",
                    "train/kl_to_clone": "KL(clone || policy) on the rollout"}


def read_run(run: Path, tags: dict[str, str] = TAGS) -> dict[str, list[tuple[int, float]]]:
    """tag -> [(step, value)] over all of a run's TensorBoard event files (a resumed run writes several)."""
    files = sorted(run.glob("tb/*/events.out.tfevents.*"))
    if not files:
        raise FileNotFoundError(f"{run} holds no TensorBoard events (expected {run}/tb/*/events.out.tfevents.*)")
    series: dict[str, dict[int, float]] = {tag: {} for tag in tags}
    for file in files:
        events = EventAccumulator(str(file))
        events.Reload()
        for tag in tags:
            if tag in events.Tags()["scalars"]:
                series[tag].update((e.step, e.value) for e in events.Scalars(tag))
    return {tag: sorted(points.items()) for tag, points in series.items()}


def write_curves(runs: list[Path], out: Path, smooth: int = 5, tags: dict[str, str] = TAGS) -> tuple[Path, Path]:
    """OUT.csv with every point, OUT.png with a running mean over `smooth` points per line; one panel per tag."""
    out.parent.mkdir(parents=True, exist_ok=True)
    data = {run.name: read_run(run, tags) for run in runs}
    csv_path = out.with_suffix(".csv")
    with csv_path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["run", "tag", "step", "value"])
        for name, series in data.items():
            for tag, points in series.items():
                writer.writerows([name, tag, step, value] for step, value in points)
    fig, axes = plt.subplots(1, len(tags), figsize=(6 * len(tags), 4), constrained_layout=True)
    for ax, (tag, label) in zip(axes, tags.items()):
        for name, series in data.items():
            points = series[tag]
            if not points:
                continue
            steps, values = zip(*points)
            means = [sum(values[max(0, i - smooth + 1):i + 1]) / len(values[max(0, i - smooth + 1):i + 1])
                     for i in range(len(values))]
            ax.plot(steps, means, label=name)
        ax.set_xlabel("agent-steps (SB3 timesteps)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    png_path = out.with_suffix(".png")
    fig.savefig(png_path, dpi=120)
    plt.close(fig)
    return csv_path, png_path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m training.curves", description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="output folders of training.train_ppo runs")
    parser.add_argument("--out", type=Path, required=True, help="path without suffix for OUT.csv and OUT.png")
    parser.add_argument("--smooth", type=int, default=5, help="running mean over this many points in the plot")
    parser.add_argument("--fine-tuning", action="store_true", help="also the completion time and the KL to the "
                        "clone (training.finetune runs)")
    args = parser.parse_args(argv)
    if args.smooth < 1:
        parser.error(f"argument --smooth: {args.smooth} must be at least 1")
    try:
        paths = write_curves(args.runs, args.out, args.smooth, TAGS | FINE_TUNING_TAGS if args.fine_tuning else TAGS)
    except FileNotFoundError as error:
        parser.error(str(error))
    print("\n".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
