"""A naive baseline of our own world: the same env and physics, but IR cast as one pymunk `segment_query_first`
per sensor ray (a Python call per ray) and the camera in the plain numpy reference (`sensors.camera_blobs`).

This is the "bare pymunk world with ray queries" design the issue compares against; it is not used by the env.
"""

from __future__ import annotations

import numpy as np
import pymunk

from chainenv import ChainEnv
from chainenv.layout import CAMERA_COLOURS
from chainenv.sensors import camera_blobs, ir_activation, ir_directions, layout_for
from chainenv.world import WorldState


class NaiveIrEnv(ChainEnv):
    """ChainEnv whose observations use one pymunk segment query per IR ray."""

    def reset(self, seed=None, options=None):
        obs = super().reset(seed=seed, options=options)
        # each robot in its own group, so that its rays skip its own disc (groups only matter within a group)
        for i, body in enumerate(self._world.bodies):
            for shape in body.shapes:
                shape.filter = pymunk.ShapeFilter(group=i + 1)
        self._filters = [pymunk.ShapeFilter(group=i + 1) for i in range(self.config.n_robots)]
        return obs

    def _ir_distances(self, state: WorldState) -> np.ndarray:
        c = state.config
        space = self._world.space
        angles = ir_directions(state)
        ux, uy = np.cos(angles), np.sin(angles)
        out = np.full(angles.shape, c.ir_range)
        filters = getattr(self, "_filters", None) or [pymunk.ShapeFilter()] * state.n_robots
        for i in range(state.n_robots):
            px, py = state.positions[i]
            for s in range(c.ir_count):
                start = (px + c.robot_radius * ux[i, s], py + c.robot_radius * uy[i, s])
                end = (start[0] + c.ir_range * ux[i, s], start[1] + c.ir_range * uy[i, s])
                hit = space.segment_query_first(start, end, 0.0, filters[i])
                if hit is not None:
                    out[i, s] = hit.alpha * c.ir_range
        return out

    def _observations(self, state: WorldState) -> dict[str, np.ndarray]:
        c = state.config
        rng = self._noise_rng
        layout = layout_for(c)
        obs = np.zeros((state.n_robots, layout.size), dtype=np.float32)
        clean = ir_activation(self._ir_distances(state), c.ir_range)
        noise = rng.normal(0.0, c.ir_noise, size=clean.shape)
        obs[:, layout.ir] = np.where(clean > 0, np.clip(clean + noise, 0.0, 1.0), 0.0)
        for colour in CAMERA_COLOURS:
            obs[:, layout.blobs(colour)] = camera_blobs(state, colour, rng).reshape(state.n_robots, -1)
        obs[np.arange(state.n_robots), layout.own_led.start + state.leds] = 1.0
        return {agent: obs[i] for i, agent in enumerate(self.possible_agents)}
