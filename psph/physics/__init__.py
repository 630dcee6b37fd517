"""Physical effects, one module each, as pure Numba kernels on flat arrays.

Every kernel takes the owned index range [i0, i1) and the local cell list `nb`
(see psph.sph.neighbours) and writes only owned entries; neighbours may be halo copies.
Nothing here knows about ranks.
"""
