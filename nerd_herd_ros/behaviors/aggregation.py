"""Aggregation (section 4.4.4, Algorithm 4.7) with the two-nearest and potential-field variants.

Specification: ``∀j d_ij < δ_aggregate``.  Algorithm 4.7: "if the nearest
agent is outside d_aggregate, turn toward the local centroid, go; otherwise
stop".  The centroid is taken over the robots the robot senses (within
``sense_range``, the radio neighbourhood), because C(i, δ_aggregate) is empty
exactly when the rule wants to use it.

* ``centroid``: ``command(+v_0 (C - p_i) / ||C - p_i||)``;
* ``two_nearest``: toward the midpoint of the two nearest sensed robots (the
  nearest alone if only one is known);
* ``potential``: toward the resultant of attractive vectors whose magnitude
  is proportional to each robot's distance.

Where the robot stops closing in (``stop_when``: the nearest robot within
δ_aggregate as in Algorithm 4.7, or the centroid within δ_aggregate, or
never) the output is a zero vector: an opinion, stand still.
A robot that knows no other robot has no opinion.
"""

from __future__ import annotations

import numpy as np

from nerd_herd_ros.behaviors.base import Behavior, Context
from nerd_herd_ros.behaviors.hierarchy import must_wait
from nerd_herd_ros.behaviors.motion import Motion, toward
from nerd_herd_ros.behaviors.operators import gather, local_centroid, nearest, neighborhood


class Aggregation(Behavior):
    name = "aggregation"
    sections = ("aggregate",)
    description = "Algorithm 4.7 (and variants): if the nearest robot is outside δ_aggregate go to the centroid."

    def step(self, ctx: Context, rows: np.ndarray) -> Motion:
        p = self.params.aggregate
        nb = ctx.nb
        idx, dist = nearest(nb, 2, p.sense_range)
        known = idx[:, 0] >= 0
        if p.variant == "centroid":
            c, _ = local_centroid(nb, p.sense_range)
            direction = c - ctx.xy
        elif p.variant == "two_nearest":
            rel = gather(nb.rel, idx)  # (n, 2, 2)
            direction = np.where((idx[:, 1] >= 0)[:, None], 0.5 * (rel[:, 0] + rel[:, 1]), rel[:, 0])
        else:
            mask = neighborhood(nb, p.sense_range)
            direction = np.where(mask[:, :, None], np.nan_to_num(nb.rel), 0.0).sum(axis=1)
        if p.stop_when == "nearest":
            far = dist[:, 0] > p.delta
        elif p.stop_when == "centroid":
            c, _ = local_centroid(nb, p.sense_range)
            far = np.hypot(c[:, 0] - ctx.xy[:, 0], c[:, 1] - ctx.xy[:, 1]) > p.delta
        else:
            far = np.ones(ctx.n, dtype=bool)
        go = known & far
        vec = toward(np.where(go[:, None], np.nan_to_num(direction), 0.0), p.speed)
        if p.hierarchical:
            vec = np.where(must_wait(ctx, p.hierarchy_radius)[:, None], 0.0, vec)
        return Motion.vector(vec, known, self.source)
