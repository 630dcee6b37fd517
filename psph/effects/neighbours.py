"""Neighbours: migrate particles to their strip's rank, sort by cell, rebuild the halo (and rebalance)."""

from psph.effects import Stage, effect


@effect("neighbours", "neighbours", wanted=lambda ctx: ctx.loop == "setup" or ctx.physics.motion)
class Neighbours(Stage):
    """Positions are fixed without motion, so the cell list of the setup serves every step."""

    name = "neighbours"
    rebuilds_halo = True

    def __init__(self, rebalance_every=50, threshold=1.05):
        self.rebalance_every, self.threshold = rebalance_every, threshold

    def run(self, s):
        d = s.domain
        owned = s.P.take(s.owned())
        if d.size > 1 and s.step % self.rebalance_every == 0 and d.imbalance(len(owned)) > self.threshold:
            s.P, s.i0, s.i1, s.nb = d.rebalance(owned)
        else:
            s.P, s.i0, s.i1, s.nb = d.redistribute(owned)
