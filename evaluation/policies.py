"""Policies for trials: the protocol, a picklable `PolicySpec`, the registry that builds specs, a random baseline.

A policy is any object with `reset(agents, seed)` and `act(observations) -> actions` (dicts keyed by agent); one
that also has `act_array(observations (N, obs) array) -> actions (N, 6) array` (rows in agent order, the same
actions as `act`: an `ArrayPolicy`) is driven through the env's array path (`ChainEnv.step_array`). An optional
`behaviours` attribute gives each robot's behaviour (0 search, 1 explore, 2 chain, 3 finished), which trials record
as *policy-reported*. Sweeps send specs, not objects, to their workers, so that process pools and Ray
can build the policy where it runs: a spec names a registered factory ("reference", "random", or one added with
`register_policy`) or an importable "package.module.attribute" factory, which works in any worker (process pools
and Ray start fresh interpreters, where a `register_policy` call made in the driver has not run).
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from chainenv import Led, make_actions
from policies.paper_pair import PAPER_PAIR


@runtime_checkable
class Policy(Protocol):
    """What `run_trial` drives: one call per control step for all robots of one env."""

    def reset(self, agents: list[str], seed: int | None) -> None: ...

    def act(self, observations: dict[str, np.ndarray]) -> dict[str, np.ndarray]: ...


@runtime_checkable
class ArrayPolicy(Policy, Protocol):
    """A policy that also acts on all robots' observations as one array: `run_trial` then skips the dicts."""

    def act_array(self, observations: np.ndarray) -> np.ndarray: ...


PolicyFactory = Callable[..., Policy]
"""factory(seed=int | None, **params) -> Policy"""


@dataclass(frozen=True)
class PolicySpec:
    """A policy by name and parameters: picklable, and canonical as a key (`params_json`)."""

    name: str
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def params_json(self) -> str:
        return json.dumps(self.params, sort_keys=True, separators=(",", ":"))

    @property
    def label(self) -> str:
        inner = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                          for k, v in sorted(self.params.items()))
        return f"{self.name}({inner})" if inner else self.name


class PolicyUnavailable(RuntimeError):
    """A spec names a policy that cannot be built here (unknown name, or its code is missing)."""


@dataclass(frozen=True)
class _Entry:
    factory: PolicyFactory
    defaults: dict[str, Any]


_REGISTRY: dict[str, _Entry] = {}


def register_policy(name: str, factory: PolicyFactory, defaults: dict[str, Any] | None = None) -> None:
    """Make `PolicySpec(name, params)` build `factory(seed=..., **defaults, **params)`; defaults join the key."""
    if "." in name or ":" in name:
        raise ValueError(f"policy name {name!r} must not contain '.' (dotted names are import paths) or ':'")
    _REGISTRY[name] = _Entry(factory, dict(defaults or {}))


def registered_policies() -> tuple[str, ...]:
    return tuple(sorted(_REGISTRY))


def resolve_spec(spec: PolicySpec) -> PolicySpec:
    """The spec with its registered defaults filled in, so that stored keys say every parameter explicitly."""
    entry = _REGISTRY.get(spec.name)
    if entry is None:
        return spec
    params = {**entry.defaults, **spec.params}
    for name, default in entry.defaults.items():  # 1 and 1.0 must make the same key
        if isinstance(default, float) and isinstance(params[name], int) and not isinstance(params[name], bool):
            params[name] = float(params[name])
    return PolicySpec(spec.name, params)


def make_policy(spec: PolicySpec, seed: int | None) -> Policy:
    """Build the policy a spec names, seeded; raises `PolicyUnavailable` with the reason if it cannot."""
    spec = resolve_spec(spec)
    if spec.name in _REGISTRY:
        factory = _REGISTRY[spec.name].factory
    elif "." in spec.name:
        factory = _import_factory(spec.name)
    else:
        raise PolicyUnavailable(f"unknown policy {spec.name!r}; registered: {', '.join(registered_policies())}, "
                                "or give an importable 'package.module.attribute' factory")
    return factory(seed=seed, **spec.params)


def _import_factory(path: str) -> PolicyFactory:
    module_name, _, attribute = path.rpartition(".")
    try:
        return getattr(importlib.import_module(module_name), attribute)
    except (ImportError, AttributeError) as error:
        raise PolicyUnavailable(f"cannot import policy factory {path!r}: {error}") from error


def _reference(seed: int | None = None, **params: Any) -> Policy:
    """The paper's controller, `policies.ChainController` (imported here so evaluation works without it)."""
    try:
        from policies import ChainController
    except ImportError as error:
        raise PolicyUnavailable("policy 'reference' needs policies.ChainController, which this checkout does not "
                                f"provide yet ({error}); use another policy, e.g. 'random'") from error
    return ChainController(**params, seed=seed)


class RandomPolicy:
    """Baseline: each robot drives random wheel speeds and shows a random LED, each redrawn now and then.

    It forms a path only by chance, which makes it the floor any controller should beat; its lit LEDs also give the
    exploration measure something to count. Wheel commands are redrawn with `p_turn` per robot and step, the LED with
    `p_led`; all draws come from one generator seeded in `reset`.
    """

    def __init__(self, seed: int | None = None, p_turn: float = 0.05, p_led: float = 0.01) -> None:
        self.p_turn = p_turn
        self.p_led = p_led
        self._rng = np.random.default_rng(seed)
        self._agents: list[str] = []

    def reset(self, agents: list[str], seed: int | None) -> None:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self._agents = list(agents)
        n = len(agents)
        self._wheels = self._rng.uniform(-1.0, 1.0, size=(n, 2))  # (n, 2)
        self._leds = self._rng.integers(0, len(Led), size=n)  # (n,)

    def act(self, observations: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        n = len(self._agents)
        turn = self._rng.random(n) < self.p_turn
        self._wheels[turn] = self._rng.uniform(-1.0, 1.0, size=(int(turn.sum()), 2))
        switch = self._rng.random(n) < self.p_led
        self._leds[switch] = self._rng.integers(0, len(Led), size=int(switch.sum()))
        actions = make_actions(self._wheels, self._leds)
        return {agent: actions[i] for i, agent in enumerate(self._agents) if agent in observations}


REFERENCE_DEFAULTS = dict(zip(("p_explore_to_chain", "p_chain_to_explore"), PAPER_PAIR))
"""The paper's best pair for (10, 1.8) and (10, 2.4), `policies.PAPER_PAIR` (2^-3, 2^-8; it prints 2^-8 as 0.004)."""

register_policy("reference", _reference, REFERENCE_DEFAULTS)
register_policy("random", RandomPolicy)
