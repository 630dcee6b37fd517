"""SPH building blocks: smoothing kernels and the cell-list neighbour search."""
