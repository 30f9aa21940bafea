"""Policies for chainenv: the paper's reference controller (and, with the `train` extra, learned policies)."""

from policies.controller import Behaviour, ChainController
from policies.params import ControllerParams

__all__ = ["Behaviour", "ChainController", "ControllerParams"]
