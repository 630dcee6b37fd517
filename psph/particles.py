"""Particles as a structure of arrays: one flat numpy array per field."""
import numpy as np

FLUID, WALL, BODY = 0, 1, 2
KIND_NAMES = {FLUID: "fluid", WALL: "wall", BODY: "body"}

FLOAT_FIELDS = ("x", "y", "vx", "vy", "ax", "ay", "m", "n", "rho", "p", "T", "U", "dUdt",
                "cp", "kappa", "mu", "rho0", "wall_vx", "wall_vy")
INT_FIELDS = {"id": np.int64, "kind": np.int32}
ALL_FIELDS = tuple(INT_FIELDS) + FLOAT_FIELDS
# Fields that describe a particle between steps; the rest are recomputed every step.
PERSISTENT = ("id", "kind", "x", "y", "vx", "vy", "m", "T", "U", "cp", "kappa", "mu", "rho0")
# What a snapshot holds (the output contract).
SNAPSHOT_FIELDS = ("id", "kind", "x", "y", "vx", "vy", "rho", "p", "T", "U", "m")


def dtype_of(name):
    return INT_FIELDS.get(name, np.float64)


class Particles:
    """A set of particles; `P["x"]` is the x array. Length-consistent by construction."""

    def __init__(self, arrays: dict):
        self.arrays = arrays

    @classmethod
    def empty(cls, n: int) -> "Particles":
        return cls({f: np.zeros(n, dtype=dtype_of(f)) for f in ALL_FIELDS})

    @classmethod
    def from_fields(cls, n: int, fields: dict) -> "Particles":
        """Particles with the given fields copied in and every other field zero."""
        P = cls.empty(n)
        for name, values in fields.items():
            P.arrays[name][:] = values
        return P

    @classmethod
    def concat(cls, parts) -> "Particles":
        return cls({f: np.concatenate([p.arrays[f] for p in parts]) for f in ALL_FIELDS})

    def __getitem__(self, name):
        return self.arrays[name]

    def __len__(self):
        return len(self.arrays["id"])

    def take(self, index) -> "Particles":
        return Particles({f: a[index] for f, a in self.arrays.items()})

    def fields(self, names, index=slice(None)) -> dict:
        return {f: self.arrays[f][index] for f in names}
