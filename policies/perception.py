"""What the reference controller reads out of a stack of observations (n robots at once).

Only the observation is used: nearest blob per camera colour, IR readings, own LED. Nothing here touches the world.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chainenv.layout import BLOB_COS, BLOB_DISTANCE, BLOB_SIN, BLOB_VALID, CAMERA_COLOURS, ObservationLayout

RED = CAMERA_COLOURS.index("red")  # camera-colour index of the prey; blue, green, yellow are 1, 2, 3 = their LED


@dataclass(frozen=True)
class Perception:
    """The nearest blob of each camera colour and the IR readings, for every robot."""

    ir: np.ndarray  # (n, ir_count) in [0, 1]
    seen: np.ndarray  # (n, 4) bool: a blob of that colour is in view (red, blue, green, yellow)
    direction: np.ndarray  # (n, 4, 2) unit vector to the nearest blob in the robot's frame (x ahead, y left)
    distance: np.ndarray  # (n, 4) measured centre distance to the nearest blob (coarse beyond 0.30 m)
    chain_count: np.ndarray  # (n,) blue, green and yellow blobs in view (chain members and the nest)
    rows: np.ndarray  # (n,) 0 .. n-1, to pick one colour per robot
    sees_chain: np.ndarray  # (n,) bool: a blue, green or yellow blob (chain member or nest) is in view
    nearest_chain_led: np.ndarray  # (n,) LED value (1..3) of the nearest chain-coloured blob in view, 0 if none

    @classmethod
    def from_observations(cls, obs: np.ndarray, layout: ObservationLayout) -> Perception:
        # the colours' blob records lie one after the other in CAMERA_COLOURS order: view them as (n, 4, K, 4)
        first, last = layout.blobs(CAMERA_COLOURS[0]), layout.blobs(CAMERA_COLOURS[-1])
        blobs = obs[:, first.start:last.stop].reshape(len(obs), len(CAMERA_COLOURS), layout.blobs_per_colour, -1)
        nearest = blobs[:, :, 0, :]  # (n, 4, 4)
        chain_count = np.count_nonzero(blobs[:, 1:, :, BLOB_VALID] > 0.5, axis=(1, 2))
        seen = nearest[..., BLOB_VALID] > 0.5
        distance = nearest[..., BLOB_DISTANCE].astype(np.float64)
        sees_chain = seen[:, 1:].any(axis=1)
        nearest_chain = np.argmin(np.where(seen[:, 1:], distance[:, 1:], np.inf), axis=1) + 1
        return cls(ir=obs[:, layout.ir].astype(np.float64), chain_count=chain_count, rows=np.arange(len(obs)),
                   seen=seen, direction=nearest[..., [BLOB_COS, BLOB_SIN]].astype(np.float64), distance=distance,
                   sees_chain=sees_chain, nearest_chain_led=np.where(sees_chain, nearest_chain, 0))

    @property
    def n(self) -> int:
        return len(self.rows)

    def sees(self, colour: np.ndarray) -> np.ndarray:
        """(n,) bool: robot i sees a blob of camera colour colour[i]."""
        return self.seen[self.rows, colour]

    def toward(self, colour: np.ndarray) -> np.ndarray:
        """(n, 2) unit vector to the nearest blob of colour[i] (meaningful only where `sees`)."""
        return self.direction[self.rows, colour]

    def linked(self, colour: np.ndarray, other: np.ndarray, link: float) -> np.ndarray:
        """(n,) bool: robot i sees a blob of colour other[i] and, when it sees one of colour[i], the nearest of each
        lie within `link` of each other (neighbours in one chain, not a stray blob of that colour)."""
        d, o = self.distance[self.rows, colour], self.distance[self.rows, other]
        to, too = self.toward(colour), self.toward(other)
        dx = o * too[:, 0] - d * to[:, 0]
        dy = o * too[:, 1] - d * to[:, 1]
        return self.sees(other) & (~self.sees(colour) | (np.sqrt(dx * dx + dy * dy) < link))

    def distance_to(self, colour: np.ndarray) -> np.ndarray:
        """(n,) measured distance to the nearest blob of colour[i]; inf where none is in view."""
        d = self.distance[self.rows, colour]
        return np.where(self.sees(colour), d, np.inf)
