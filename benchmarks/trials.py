"""Trial throughput: trials per hour for (N, D) = (10, 1.8) with the paper's pair `policies.PAPER_PAIR`
(2^-3, 2^-8), which the paper prints as (0.125, 0.004).

Estimated from a fixed number of control steps, not from whole trials (a failing trial is 83,334 steps): each
worker process runs the reference controller from a fresh trial for STEPS steps (timing env.step + act), and the
aggregate rate over all workers, run at the same time, gives

    trials per hour <= aggregate steps/s * 3600 / 83,334     (every trial running to the 10,000 s limit),

a lower bound on the real figure, since a successful trial stops 100 s after its path forms. The single-process
rate is shown beside it.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor

from benchmarks.common import ControllerDriver, make_env, run_block, table
from policies.paper_pair import PAPER_PAIR
from policies.protocol import steps_for

N, D = 10, 1.8
STEPS = 2500  # 300 s of simulated time per worker, after the warm-up
WARMUP = 50
TRIAL_STEPS = steps_for(10_000, 0.12)  # 83,334


def _worker(seed: int) -> float:
    """Control steps per second of one trial's first STEPS steps."""
    env = make_env(N, D)
    driver = ControllerDriver(env, seed)
    obs, _ = env.reset(seed=seed)
    driver.reset(env, seed)
    _, obs = run_block(env, driver, obs, WARMUP)
    rate, _ = run_block(env, driver, obs, STEPS)
    return rate.steps / rate.total_s


def run() -> str:
    cores = os.cpu_count() or 1
    single = _worker(0)
    with ProcessPoolExecutor(cores) as pool:
        rates = list(pool.map(_worker, range(1, cores + 1)))
    aggregate = sum(rates)
    rows = [["1 process", single, single * 0.12, single * 3600 / TRIAL_STEPS],
            [f"{cores} processes (all cores)", aggregate, aggregate * 0.12, aggregate * 3600 / TRIAL_STEPS]]
    note = (f"\nMethod: each process runs the reference controller {PAPER_PAIR} on (N, D) = ({N}, {D}) for "
            f"{STEPS} control steps after {WARMUP} warm-up steps; trials/hour = steps/s x 3600 / {TRIAL_STEPS:,} "
            "(every trial to the time limit), a lower bound. The machine is shared: the all-core figure includes "
            "whatever else runs.\n")
    return table(f"Trial throughput, (N, D) = ({N}, {D}), P = {PAPER_PAIR}",
                 ["workers", "control steps/s", "simulated s / wall s", "trials/hour (lower bound)"], rows) + note


if __name__ == "__main__":
    print(run())
