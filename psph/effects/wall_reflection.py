"""Impermeable walls and bodies (psph.physics.boundaries.reflect_at_walls), right after the drift,
so the cell list, halo and blow-up check see the reflected positions. Wanted with motion when the
scene has closed walls or bodies and walls.reflect is on."""

import math

import numpy as np

from psph.effects import Stage, effect
from psph.physics import boundaries
from psph.physics.fields import Fields
from psph.scene.layout import NO_WALL_PARTICLES

SIDES = ("left", "right", "bottom", "top")


def closed_sides(scene) -> dict:
    return {side: scene["walls"][side]["type"] not in NO_WALL_PARTICLES for side in SIDES}


def bodies(scene) -> list:
    return [(b["center"][0], b["center"][1], b["radius"]) for b in scene.get("bodies", [])]


def wanted(ctx) -> bool:
    scene = ctx.scene
    reflect = scene["walls"].get("reflect", True)
    return ctx.physics.motion and reflect and (bool(bodies(scene)) or any(closed_sides(scene).values()))


@effect("wall_reflection", "positions", wanted=wanted, loops=("step",))
class WallReflection(Stage):
    name = "wall_reflection"
    fields = Fields(order=("kind", "x", "y", "vx", "vy"), writes=("x", "y", "vx", "vy"))

    def __init__(self, faces, bodies):
        self.faces = tuple(float(f) for f in faces)
        self.bodies = np.array(bodies, dtype=np.float64).reshape(-1, 3)
        self.reflected = 0  # particles reflected on this rank so far

    @classmethod
    def build(cls, ctx):
        Lx, Ly = ctx.layout.extent
        closed = closed_sides(ctx.scene)
        faces = (
            0.0 if closed["left"] else -math.inf,
            Lx if closed["right"] else math.inf,
            0.0 if closed["bottom"] else -math.inf,
            Ly if closed["top"] else math.inf,
        )
        return cls(faces, bodies(ctx.scene))

    def run(self, s):
        P = s.P
        self.reflected += boundaries.reflect_at_walls(
            s.i0, s.i1, P["kind"], self.faces, self.bodies, P["x"], P["y"], P["vx"], P["vy"]
        )
