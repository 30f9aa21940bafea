"""Env throughput: robot-steps per second and real-time factor for N = 5 ... 100, random actions and the
reference controller, one process, no rendering."""

from __future__ import annotations

from benchmarks.common import measure, table

SIZES = (5, 10, 20, 50, 100)
STEPS = {5: 1000, 10: 1000, 20: 800, 50: 400, 100: 250}  # per timed block; the best of 3 blocks is reported


def run() -> str:
    rows = []
    for n in SIZES:
        rnd = measure(n, "random", STEPS[n])
        ctl = measure(n, "controller", STEPS[n])
        rows.append([n, rnd.robot_steps_per_s, rnd.real_time_factor(), ctl.robot_steps_per_s,
                     ctl.env_robot_steps_per_s, f"{ctl.act_share:.0%}", ctl.real_time_factor()])
    return table("Env throughput (one process, D = 1.8)",
                 ["N", "random: robot-steps/s", "random: real-time x", "controller: robot-steps/s",
                  "controller: env.step alone", "controller: act share", "controller: real-time x"], rows)


if __name__ == "__main__":
    print(run())
