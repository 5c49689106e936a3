"""Dispersion (section 4.4.3): Centroid-Disperse (Alg 4.5), Neighbor-Disperse (Alg 4.6), potential field.

Specification: ``∀j d_ij > δ_disperse`` with ``δ_disperse > δ_avoid``.  All
variants act only while some known robot is within δ_disperse; otherwise the
behavior has no opinion (a dispersed robot stops, Figure 4-6).

* ``centroid``: ``command(-v_0 (C(i, δ) - p_i) / ||C(i, δ) - p_i||)``.
* ``neighbor``: the two nearest within δ; the negative of the bisector of
  their directions (one neighbour: straight away from it; two in opposite
  directions: perpendicular to them).
* ``potential``: repulsive vectors from every robot within δ, of magnitude
  ``(δ - d) / δ`` (the thesis says the magnitude was "proportional to" the
  distance; repulsion that grows with distance would push hardest from the
  farthest robot, so we read it as growing with nearness); the robot moves at
  v_0 along the resultant.
"""

from __future__ import annotations

import numpy as np

from nerd_herd_ros.behaviors.base import Behavior, Context
from nerd_herd_ros.behaviors.hierarchy import must_wait
from nerd_herd_ros.behaviors.motion import Motion, toward
from nerd_herd_ros.behaviors.operators import gather, local_centroid, nearest, neighborhood


def _units(rel: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(rel, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(norm > 1e-9, rel / norm, 0.0)


class Dispersion(Behavior):
    name = "dispersion"
    sections = ("disperse",)
    description = "Algorithms 4.5 / 4.6 / potential field: move away from robots within δ_disperse."

    def step(self, ctx: Context, rows: np.ndarray) -> Motion:
        p = self.params.disperse
        nb = ctx.nb
        if p.variant == "centroid":
            c, count = local_centroid(nb, p.delta)
            active = count > 0
            direction = -(c - ctx.xy)
        elif p.variant == "neighbor":
            idx, dist = nearest(nb, 2, p.delta)
            u = np.nan_to_num(_units(gather(nb.rel, idx)))  # (n, 2, 2), zero where missing
            active = idx[:, 0] >= 0
            bis = u[:, 0] + u[:, 1]
            opposite = (idx[:, 1] >= 0) & (np.linalg.norm(bis, axis=1) < 1e-6)
            perp = np.column_stack([-u[:, 0, 1], u[:, 0, 0]])
            direction = np.where(opposite[:, None], perp, -bis)
        else:
            mask = neighborhood(nb, p.delta)
            weight = np.where(mask, (p.delta - nb.dist) / max(p.delta, 1e-9), 0.0)
            push = -(np.nan_to_num(_units(nb.rel)) * weight[:, :, None]).sum(axis=1)
            active = mask.any(axis=1)
            direction = push
        vec = toward(np.where(active[:, None], direction, 0.0), p.speed)
        if p.hierarchical:
            vec = np.where(must_wait(ctx, p.hierarchy_radius)[:, None], 0.0, vec)
        return Motion.vector(vec, active, self.source)
