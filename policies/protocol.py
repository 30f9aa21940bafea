"""The trial protocol the main job (`policies.run`) and evaluation's trials share, so that one reproduces the other.

A trial is fixed by its env seed; the policy's seed is derived from it (`default_policy_seed`), independent of the
env's streams, and a time limit becomes a whole number of control steps (`steps_for`).
"""

from __future__ import annotations

import math

import numpy as np

POLICY_SEED_STREAM = 0x5EED  # separates the policy's seed from the env's, which derive from the same trial seed


def default_policy_seed(seed: int) -> int:
    """The policy seed a trial uses when none is given: derived from the trial seed, independent of the env's."""
    return int(np.random.SeedSequence([seed, POLICY_SEED_STREAM]).generate_state(1)[0])


def steps_for(time_limit: float, control_dt: float) -> int:
    """Control steps of a trial of `time_limit` seconds: the first step at or past the limit (float noise aside)."""
    return math.ceil(time_limit / control_dt - 1e-9)
