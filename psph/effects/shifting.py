"""Particle shifting (stabilisers.shifting > 0, with motion; psph.physics.stabilisers), the last
position change of a step.

It runs after the step's rates and kick, before the blow-up check: the cell list is the one
built for exactly these positions (nothing moved since the neighbours phase), so the gather is
complete; every rate of the step saw the unshifted positions; the next step's neighbours phase
rebuilds the cells and halo from the shifted ones, and the blow-up check sees them.
"""

import math

from psph.effects import Stage, effect
from psph.physics import stabilisers
from psph.sph.kernels import KERNELS, kernel_w, normalisation


def coefficient(scene) -> float:
    return float(scene.get("stabilisers", {}).get("shifting", 0.0))


@effect(
    "shifting", "end_of_step", wanted=lambda ctx: ctx.physics.motion and coefficient(ctx.scene) > 0, loops=("step",)
)
class Shifting(Stage):
    name = "shifting"
    fields = stabilisers.SHIFTING

    def __init__(self, coefficient: float, w_dx: float, max_shift: float, region):
        self.coefficient, self.w_dx, self.max_shift = coefficient, w_dx, max_shift  # coefficient = A h^2
        self.region = tuple(float(e) for e in region)  # (x0, x1, y0, y1) a shift may not leave
        self.largest = 0.0  # largest shift of the last call on this rank

    @classmethod
    def build(cls, ctx):
        scene, layout = ctx.scene, ctx.layout
        h = layout.h
        kernel = KERNELS[scene["particles"]["kernel"]]
        w_dx = float(kernel_w(kernel, layout.dx / h, normalisation(kernel, 2, h)))
        region = ()  # no wall to keep off along a periodic axis
        for length, periodic in zip(layout.extent, layout.periodic):
            region += (-math.inf, math.inf) if periodic else (0.0, length)
        return cls(coefficient(scene) * h * h, w_dx, stabilisers.MAX_SHIFT * layout.dx, region)

    def run(self, s):
        shifting = (self.coefficient, stabilisers.ANTI_CLUMPING, self.w_dx, self.max_shift, self.region)
        self.largest = stabilisers.shift_positions(s.i0, s.i1, s.nb, s.kp, shifting, stabilisers.SHIFTING.arrays(s.P))
