"""Cell-linked-list neighbour search on a global grid of square cells.

The grid is fixed by the scene (origin and cell size >= kernel support), never by the rank
layout. Particles are kept sorted by (column, row, id), column-major, so one column is one
contiguous run of particles and the three cells (row-1, row, row+1) of a column form one
contiguous segment. Every pair loop therefore visits the neighbours of a particle in an
order that depends only on the global grid and particle ids: the sum is the same, bit for
bit, on any number of ranks.
"""
import numpy as np
from numba import njit


class Grid:
    """Global cell grid: origin (x0, y0), square cells of side `cell`, ncx columns x ncy rows."""

    def __init__(self, x0: float, y0: float, x1: float, y1: float, cell: float):
        self.x0, self.y0, self.cell = float(x0), float(y0), float(cell)
        self.ncx = max(1, int(np.ceil((x1 - x0) / cell)))
        self.ncy = max(1, int(np.ceil((y1 - y0) / cell)))
        self.x1 = self.x0 + self.ncx * cell
        self.y1 = self.y0 + self.ncy * cell

    def column_of(self, x):
        return np.clip(((np.asarray(x) - self.x0) / self.cell).astype(np.int64), 0, self.ncx - 1)


@njit(cache=True)
def cell_coordinates(x, y, x0, y0, inv_cell, ncx, ncy, cx, cy):
    """Column and row of each particle, clipped to the grid (non-finite positions go to cell 0;
    the blow-up check reports them)."""
    for i in range(x.shape[0]):
        fx = (x[i] - x0) * inv_cell
        fy = (y[i] - y0) * inv_cell
        if not (np.isfinite(fx) and np.isfinite(fy)):
            cx[i] = 0
            cy[i] = 0
            continue
        ix = int(fx) if fx > 0.0 else 0
        iy = int(fy) if fy > 0.0 else 0
        cx[i] = min(ix, ncx - 1)
        cy[i] = min(iy, ncy - 1)


@njit(cache=True)
def sort_by_cell(cx, cy, ids, col_lo, ncols, ncy):
    """Permutation ordering particles by (column, row, id) and the cell start offsets.

    Counting sort by cell (O(N)), then insertion sort by id inside each cell (a handful of
    particles). Returns (order, cell_start) with cell_start of length ncols*ncy + 1.
    """
    n = cx.shape[0]
    ncell = ncols * ncy
    count = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(n):
        count[(cx[i] - col_lo) * ncy + cy[i] + 1] += 1
    for c in range(ncell):
        count[c + 1] += count[c]
    cell_start = count.copy()
    fill = count[:ncell].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = (cx[i] - col_lo) * ncy + cy[i]
        order[fill[c]] = i
        fill[c] += 1
    for c in range(ncell):
        a = cell_start[c]
        b = cell_start[c + 1]
        for k in range(a + 1, b):
            v = order[k]
            key = ids[v]
            m = k - 1
            while m >= a and ids[order[m]] > key:
                order[m + 1] = order[m]
                m -= 1
            order[m + 1] = v
    return order, cell_start


@njit(cache=True)
def cell_starts(cx, cy, col_lo, ncols, ncy):
    """Cell start offsets for particles already sorted by cell."""
    ncell = ncols * ncy
    start = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(cx.shape[0]):
        start[(cx[i] - col_lo) * ncy + cy[i] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    return start


@njit(cache=True)
def neighbour_segment(nb, i, s):
    """Index range [a, b) of the particles in column (column of i) - 1 + s, rows row-1..row+1.

    nb = (cx, cy, cell_start, col_lo, ncols, ncy): the local cell list.
    """
    cx, cy, cell_start, col_lo, ncols, ncy = nb
    col = cx[i] - 1 + s - col_lo
    if col < 0 or col >= ncols:
        return 0, 0
    r0 = cy[i] - 1
    if r0 < 0:
        r0 = 0
    r1 = cy[i] + 1
    if r1 > ncy - 1:
        r1 = ncy - 1
    return cell_start[col * ncy + r0], cell_start[col * ncy + r1 + 1]


@njit(cache=True)
def count_pairs(nb, i0, i1, x, y, support2):
    """Pairs (i, j != i) within the kernel support, i in [i0, i1): the pair interactions a pass evaluates."""
    total = 0
    for i in range(i0, i1):
        for s in range(3):
            a, b = neighbour_segment(nb, i, s)
            for j in range(a, b):
                dx = x[i] - x[j]
                dy = y[i] - y[j]
                if j != i and dx * dx + dy * dy < support2:
                    total += 1
    return total
