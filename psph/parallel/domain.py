"""Strip decomposition along x on the global cell grid, migration, halo exchange, load balance.

Rank r owns the cell columns [edges[r], edges[r+1]). Because a cell is at least the kernel
support wide, a rank's halo is exactly the last column of its left neighbour and the first
column of its right neighbour. Local arrays are laid out [left halo | owned | right halo],
all sorted by (column, row, id), which is the global order: neighbour sums are therefore
the same on any number of ranks (see psph.sph.neighbours).
"""
import numpy as np

from psph.errors import PsphError
from psph.particles import ALL_FIELDS, PERSISTENT, Particles, dtype_of
from psph.sph.neighbours import cell_coordinates, cell_starts, sort_by_cell

INT_NAMES = tuple(f for f in ALL_FIELDS if dtype_of(f) != np.float64)


def balanced_edges(column_counts: np.ndarray, size: int) -> np.ndarray:
    """Column edges giving each rank about the same number of particles, >= 1 column each."""
    ncx = len(column_counts)
    if size > ncx:
        raise PsphError(f"too many ranks: {size} ranks need at least {size} cell columns but the scene has "
                        f"{ncx}; use at most {ncx} ranks or a smaller particles.dx")
    cum = np.concatenate([[0], np.cumsum(column_counts)])
    total = cum[-1]
    edges = [0]
    for r in range(1, size):
        target = total * r / size
        e = int(np.argmin(np.abs(cum - target)))
        e = min(max(e, edges[-1] + 1), ncx - (size - r))
        edges.append(e)
    edges.append(ncx)
    return np.array(edges, dtype=np.int64)


class Domain:
    """This rank's strip and the operations that move particles between ranks."""

    def __init__(self, comm, grid):
        self.comm, self.grid = comm, grid
        self.rank, self.size = comm.rank, comm.size
        self.left = self.rank - 1 if self.rank > 0 else -1
        self.right = self.rank + 1 if self.rank < self.size - 1 else -1
        self.edges = None
        self.rebalances = 0
        self.halo_sizes = (0, 0)
        self.halo_bytes = 0       # bytes sent by halo updates, cumulative
        self._send = (slice(0, 0), slice(0, 0))

    # --- ownership ----------------------------------------------------------------------
    def owner(self, column):
        return np.searchsorted(self.edges, column, side="right") - 1

    def columns(self, P):
        cx = np.empty(len(P), np.int64)
        cy = np.empty(len(P), np.int64)
        g = self.grid
        cell_coordinates(P["x"], P["y"], g.x0, g.y0, 1.0 / g.cell, g.ncx, g.ncy, cx, cy)
        return cx, cy

    def distribute(self, P_global: Particles):
        """Initial strips from the global layout (built identically on every rank)."""
        cx, _ = self.columns(P_global)
        self.edges = balanced_edges(np.bincount(cx, minlength=self.grid.ncx), self.size)
        mine = self.owner(cx) == self.rank
        return self.redistribute(P_global.take(np.nonzero(mine)[0]))

    # --- migration, sorting, halo build ------------------------------------------------------
    def migrate(self, owned: Particles) -> Particles:
        """Send every particle to the rank owning its column (ids and all fields kept)."""
        if self.size == 1:
            return owned
        cx, _ = self.columns(owned)
        dest = self.owner(cx)
        order = np.argsort(dest, kind="stable")
        counts = np.bincount(dest, minlength=self.size).astype(np.int64)
        floats = [f for f in ALL_FIELDS if f not in INT_NAMES]
        fbuf = np.stack([owned[f][order] for f in floats], axis=1)
        ibuf = np.stack([owned[f][order].astype(np.int64) for f in INT_NAMES], axis=1)
        frecv = self.comm.alltoallv_rows(fbuf, counts)
        irecv = self.comm.alltoallv_rows(ibuf, counts)
        arrays = {f: np.ascontiguousarray(frecv[:, k]) for k, f in enumerate(floats)}
        arrays.update({f: irecv[:, k].astype(dtype_of(f)) for k, f in enumerate(INT_NAMES)})
        return Particles(arrays)

    def redistribute(self, owned: Particles):
        """Migrate, sort by (column, row, id) and build the halo.

        Returns (P, i0, i1, nb): local particles [left halo | owned | right halo], the owned
        range and the cell list tuple for the pair kernels.
        """
        owned = self.migrate(owned)
        lo, hi = int(self.edges[self.rank]), int(self.edges[self.rank + 1])
        cx, cy = self.columns(owned)
        order, start = sort_by_cell(cx, cy, owned["id"], lo, hi - lo, self.grid.ncy)
        owned = owned.take(order)
        ncy = self.grid.ncy
        n = len(owned)
        send_left = slice(0, int(start[ncy]))
        send_right = slice(int(start[(hi - lo - 1) * ncy]), n)
        # a new halo carries the persistent fields; derived ones are refreshed by update_halo
        halos = self._exchange(owned, send_left, send_right, PERSISTENT)
        return self._assemble(owned, halos, lo, hi)

    def _exchange(self, owned, send_left, send_right, fields):
        """Halo particles (left, right) received from the neighbours, with `fields` filled."""
        comm = self.comm
        nl_send = send_left.stop - send_left.start
        nr_send = send_right.stop - send_right.start
        # my left column goes left (their right halo); my right column goes right
        n_right_halo = comm.shift_count(nl_send, self.left, self.right)
        n_left_halo = comm.shift_count(nr_send, self.right, self.left)
        halos = []
        for sl, dest, src, nrecv in ((send_left, self.left, self.right, n_right_halo),
                                     (send_right, self.right, self.left, n_left_halo)):
            H = Particles.empty(nrecv)
            self._pack_shift(owned, sl, dest, src, H, slice(0, nrecv), fields)
            halos.append(H)
        self._send = (send_left, send_right)
        self.halo_sizes = (n_left_halo, n_right_halo)
        return halos

    def _pack_shift(self, src_P, send_slice, dest, src, dst_P, dst_slice, fields):
        floats = [f for f in fields if f not in INT_NAMES]
        ints = [f for f in fields if f in INT_NAMES]
        nrecv = dst_slice.stop - dst_slice.start
        for group, dtype in ((floats, np.float64), (ints, np.int64)):
            if not group:
                continue
            buf = np.empty((send_slice.stop - send_slice.start, len(group)), dtype)
            for k, f in enumerate(group):
                buf[:, k] = src_P[f][send_slice]
            got = self.comm.shift(buf, dest, src, nrecv if src >= 0 else 0)
            if src >= 0:
                for k, f in enumerate(group):
                    dst_P[f][dst_slice] = got[:, k]
            if dest >= 0:
                self.halo_bytes += buf.nbytes

    def _assemble(self, owned, halos, lo, hi):
        right_halo, left_halo = halos
        P = Particles.concat([left_halo, owned, right_halo])
        i0 = len(left_halo)
        i1 = i0 + len(owned)
        col_lo = lo - 1 if self.left >= 0 else lo
        col_hi = hi + 1 if self.right >= 0 else hi
        cx, cy = self.columns(P)
        start = cell_starts(cx, cy, col_lo, col_hi - col_lo, self.grid.ncy)
        self._layout = (i0, i1)
        nb = (cx, cy, start, col_lo, col_hi - col_lo, self.grid.ncy)
        return P, i0, i1, nb

    def update_halo(self, P, fields):
        """Refresh `fields` of the halo copies from their owners (positions unchanged)."""
        if self.size == 1 or not fields:
            return
        i0, i1 = self._layout
        send_left, send_right = self._send
        shift = lambda s: slice(s.start + i0, s.stop + i0)  # owned slices -> local indices
        nl, nr = self.halo_sizes
        self._pack_shift(P, shift(send_left), self.left, self.right, P, slice(i1, i1 + nr), fields)
        self._pack_shift(P, shift(send_right), self.right, self.left, P, slice(0, nl), fields)

    # --- load balance ---------------------------------------------------------------------
    def imbalance(self, n_owned: int) -> float:
        counts = self.comm.allgather_int(n_owned)
        return float(counts.max() / max(counts.min(), 1))

    def rebalance(self, owned: Particles):
        """Move strip edges so each rank holds about the same number of particles."""
        cx, _ = self.columns(owned)
        counts = self.comm.sum_int_array(np.bincount(cx, minlength=self.grid.ncx))
        self.edges = balanced_edges(counts, self.size)
        self.rebalances += 1
        return self.redistribute(owned)
