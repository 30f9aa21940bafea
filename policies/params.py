"""The reference controller's distances and gains that the paper does not publish (twodee's details).

Choosing them is part of building the model. Each field has its default, the range we hold physically plausible
and what it does; `docs/model.md` lists them with the value chosen and how (calibrated only on the calibration set
of issue 11: (10, 1.8) and (10, 2.4) with the paper's pair, seeds 0-99). The other numbers of the controller are
the paper's own (P(e->c), P(c->e), 120 degrees, 30 cm) or SPEC choices, and are constants in `policies.controller`
and `policies.schemas`.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field
from typing import Any


def _param(default: float, plausible: tuple[float, float], text: str) -> Any:
    return field(default=default, metadata={"plausible": plausible, "help": text})


@dataclass(frozen=True)
class ControllerParams:
    """Unpublished distances (metres) and motor-schema gains of the reference controller."""

    chain_spacing: float = _param(0.30, (0.25, 0.30), "a chain member closes in on its previous neighbour when "
                                  "farther than this (paper: 'roughly 30 cm'; the camera is precise up to 0.30 m)")
    spacing_deadband: float = _param(0.04, (0.0, 0.08), "a member backs off when closer than chain_spacing - this")
    orbit_radius: float = _param(0.30, (0.20, 0.35), "distance at which an explorer passes round the chain "
                                 "member (or nest) it follows")
    prey_join_distance: float = _param(0.0, (0.0, 0.45), "an explorer heading for a prey it sees joins the chain "
                                       "(Fig. 4, Explore -> Chain (ii)) once the member it follows is measured "
                                       "farther than this (0, the paper's literal reading: at once; 0.30 before "
                                       "issue 11's explore change)")
    align_gain: float = _param(0.6, (0.2, 1.0), "weight of the alignment schema (Fig. 3b) against the spacing "
                               "pull (1)")
    tail_prey_pull: float = _param(1.0, (0.0, 1.0), "weight of a tail's lean towards a prey it sees (calibrated, "
                                   "issue 11; 0.5 before)")
    finished_reach: float = _param(0.30, (0.30, 0.45), "a finished robot closes in on the prey only while its "
                                   "previous neighbour is measured within this (0.375 = the camera's first coarse "
                                   "bin, 0.30-0.45 m)")
    nest_look_steps: float = _param(160.0, (0.0, 160.0), "control steps an explorer back at the nest from a chain "
                                    "it left passes round the nest looking for a chain before it may start one "
                                    "(calibrated, issue 11; 0 before)")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ValueError(f"controller parameter {f.name!r} = {value!r} must be a finite number >= 0")
            object.__setattr__(self, f.name, float(value))


def controller_params(**changes: Any) -> ControllerParams:
    """`ControllerParams` with some fields changed; an unknown name raises ValueError naming the nearest field."""
    names = [f.name for f in dataclasses.fields(ControllerParams)]
    for key in changes:
        if key not in names:
            close = difflib.get_close_matches(key, names, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ValueError(f"unknown controller parameter {key!r}{hint} (known: {', '.join(names)})")
    return ControllerParams(**changes)


DEFAULT_PARAMS = ControllerParams()
