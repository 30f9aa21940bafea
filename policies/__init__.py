"""Policies for chainenv: the paper's reference controller (and, with the `train` extra, learned policies)."""

from policies.controller import Behaviour, ChainController
from policies.paper_pair import PAPER_PAIR
from policies.params import ControllerParams
from policies.protocol import default_policy_seed

__all__ = ["PAPER_PAIR", "Behaviour", "ChainController", "ControllerParams", "default_policy_seed"]
