"""physics.hydrostatic_reference (psph.physics.relaxation): the momentum pass sees p - p_h.

The subtracting stage runs just before the rates pass (after the wall condition, which needs the
absolute p); the restoring stage right after it adds p_h back and the exact -rho_ref g / rho that
the pair sum of p_h would have given, so every other reader sees the absolute pressure.
"""

from psph.effects import Stage, effect
from psph.physics import buoyancy, eos, relaxation
from psph.physics.fields import Fields, combine

SHIFTED = Fields(order=("r", "p"), writes=("p",))  # relaxation.shift_pressure
RESTORED = Fields(order=("kind", "rho", "ax", "ay"), writes=("ax", "ay"))  # relaxation.restore_hydrostatic_gradient


def wanted(ctx) -> bool:
    return ctx.physics.motion and ctx.scene["physics"].get("hydrostatic_reference", False)


@effect("hydrostatic_reference", "pressure_reference", wanted=wanted)
class HydrostaticReference(Stage):
    name = "hydrostatic_reference"
    fields = SHIFTED
    sign = -1.0

    def __init__(self, p_c: float, rho_ref: float, gravity: tuple, centre: tuple):
        self.p_c, self.rho_ref, self.gravity, self.centre = p_c, rho_ref, gravity, centre

    @classmethod
    def build(cls, ctx):
        scene = ctx.scene
        law, par = eos.law_parameters(scene["eos"])
        rho_ref = float(scene["material"]["rho0"])
        p_c = float(eos.pressure_of(law, par, rho_ref, rho_ref, float(scene["initial"]["T"])))
        centre = tuple(0.5 * float(e) for e in ctx.layout.extent)
        return cls(p_c, rho_ref, buoyancy.uniform_gravity(scene), centre)

    def run(self, s):
        relaxation.shift_pressure(
            s.i0, s.i1, self.sign, self.p_c, self.rho_ref, self.gravity, self.centre, *SHIFTED.arrays(s.P)
        )


@effect("hydrostatic_restore", "pressure_restore", wanted=wanted)
class HydrostaticRestore(HydrostaticReference):
    name = "hydrostatic_restore"
    fields = combine(SHIFTED, RESTORED)
    sign = 1.0

    def run(self, s):
        super().run(s)
        relaxation.restore_hydrostatic_gradient(
            s.i0, s.i1, s.P["kind"], self.rho_ref, self.gravity, s.P["rho"], s.P.vector("a")
        )
