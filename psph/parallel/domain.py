"""Strip decomposition along x on the global cell grid, migration, halo exchange, load balance.

Rank r owns the cell columns [edges[r], edges[r+1]). Because a cell is at least the kernel
support wide, a rank's halo is exactly the last column of its left neighbour and the first
column of its right neighbour. Local arrays are laid out [left halo | owned | right halo],
all sorted by (column, row, id), which is the global order: neighbour sums are therefore
the same on any number of ranks (see psph.sph.neighbours).

Messages carry many fields as the columns of one float64 matrix; integer fields travel as
their int64 bit patterns viewed as float64, so every value arrives bit for bit.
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


def pack(P: Particles, fields, index) -> np.ndarray:
    """Rows P[index] of `fields` as one (rows, len(fields)) float64 matrix."""
    rows = len(range(*index.indices(len(P)))) if isinstance(index, slice) else len(index)
    buf = np.empty((rows, len(fields)), np.float64)
    for k, f in enumerate(fields):
        col = P[f][index]
        if f in INT_NAMES:
            col = col.astype(np.int64).view(np.float64)
        buf[:, k] = col
    return buf


def unpack(buf: np.ndarray, fields, P: Particles, dst=slice(None)):
    """Inverse of pack: write the columns of buf into P[f][dst]."""
    for k, f in enumerate(fields):
        col = buf[:, k]
        if f in INT_NAMES:
            col = np.ascontiguousarray(col).view(np.int64).astype(dtype_of(f))
        P[f][dst] = col


class Domain:
    """This rank's strip and the operations that move particles between ranks.

    Counters (cumulative, this rank): migrated = particles sent to another rank because
    they crossed a strip edge, rebalance_moved = particles sent because the edges moved,
    migration_bytes, halo_bytes (sent by halo builds and refreshes), halo_updates,
    rebalances (times the strip edges actually moved).
    """

    def __init__(self, comm, grid):
        self.comm, self.grid = comm, grid
        self.rank, self.size = comm.rank, comm.size
        self.left = self.rank - 1 if self.rank > 0 else -1
        self.right = self.rank + 1 if self.rank < self.size - 1 else -1
        self.edges = None
        self.rebalances = 0
        self.migrated = 0
        self.rebalance_moved = 0
        self.migration_bytes = 0
        self.halo_sizes = (0, 0)
        self.halo_bytes = 0
        self.halo_updates = 0
        self._send = (slice(0, 0), slice(0, 0))
        self._layout = (0, 0)

    def stats(self) -> dict:
        """This rank's decomposition counters, for the run log."""
        return dict(columns=[int(self.edges[self.rank]), int(self.edges[self.rank + 1])] if self.edges is not None
                    else None, halo=list(self.halo_sizes), migrated=self.migrated,
                    rebalance_moved=self.rebalance_moved,
                    migration_bytes=self.migration_bytes, halo_bytes=self.halo_bytes,
                    halo_updates=self.halo_updates, rebalances=self.rebalances)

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
    def migrate(self, owned: Particles, rebalancing=False) -> Particles:
        """Send every particle whose column another rank owns to that rank (ids and all fields
        kept). Only the leavers travel; the others stay in place."""
        if self.size == 1:
            return owned
        cx, _ = self.columns(owned)
        dest = self.owner(cx)
        leaving = np.nonzero(dest != self.rank)[0]
        leaving = leaving[np.argsort(dest[leaving], kind="stable")]
        counts = np.bincount(dest[leaving], minlength=self.size).astype(np.int64)
        recv = self.comm.alltoallv_rows(pack(owned, ALL_FIELDS, leaving), counts)
        if rebalancing:
            self.rebalance_moved += len(leaving)
        else:
            self.migrated += len(leaving)
        self.migration_bytes += len(leaving) * len(ALL_FIELDS) * 8
        if len(leaving) == 0 and len(recv) == 0:
            return owned
        stay = np.ones(len(owned), bool)
        stay[leaving] = False
        arrived = Particles.empty(len(recv))
        unpack(recv, ALL_FIELDS, arrived)
        return Particles.concat([owned.take(stay), arrived])

    def redistribute(self, owned: Particles, rebalancing=False):
        """Migrate, sort by (column, row, id) and build the halo.

        Returns (P, i0, i1, nb): local particles [left halo | owned | right halo], the owned
        range and the cell list tuple for the pair kernels.
        """
        owned = self.migrate(owned, rebalancing)
        lo, hi = int(self.edges[self.rank]), int(self.edges[self.rank + 1])
        cx, cy = self.columns(owned)
        order, start = sort_by_cell(cx, cy, owned["id"], lo, hi - lo, self.grid.ncy)
        ncy = self.grid.ncy
        n = len(owned)
        send_left = slice(0, int(start[ncy]))
        send_right = slice(int(start[(hi - lo - 1) * ncy]), n)
        # a new halo carries the persistent fields; derived ones are refreshed by update_halo
        left_halo, right_halo = self._build_halos(owned, order, send_left, send_right)
        owned = owned.take(order)
        P = Particles.concat([left_halo, owned, right_halo]) if len(left_halo) + len(right_halo) else owned
        i0 = len(left_halo)
        i1 = i0 + n
        self._send = (send_left, send_right)
        self._layout = (i0, i1)
        col_lo = lo - 1 if self.left >= 0 else lo
        col_hi = hi + 1 if self.right >= 0 else hi
        (lcx, lcy), (rcx, rcy) = self.columns(left_halo), self.columns(right_halo)
        cx_all = np.concatenate([lcx, cx[order], rcx])
        cy_all = np.concatenate([lcy, cy[order], rcy])
        cell_start = cell_starts(cx_all, cy_all, col_lo, col_hi - col_lo, ncy)
        nb = (cx_all, cy_all, cell_start, col_lo, col_hi - col_lo, ncy)
        return P, i0, i1, nb

    def _build_halos(self, owned, order, send_left, send_right):
        """(left halo, right halo) received from the neighbours, with the persistent fields."""
        comm = self.comm
        if self.size == 1:
            return Particles.empty(0), Particles.empty(0)
        # my first column goes left (their right halo); my last column goes right
        n_right = comm.shift_count(send_left.stop - send_left.start, self.left, self.right)
        n_left = comm.shift_count(send_right.stop - send_right.start, self.right, self.left)
        halos = []
        for sl, dest, src, nrecv in ((send_left, self.left, self.right, n_right),
                                     (send_right, self.right, self.left, n_left)):
            buf = pack(owned, PERSISTENT, order[sl] if dest >= 0 else order[:0])
            got = comm.shift(buf, dest, src, nrecv if src >= 0 else 0)
            if dest >= 0:
                self.halo_bytes += buf.nbytes
            H = Particles.empty(len(got))
            unpack(got, PERSISTENT, H)
            halos.append(H)
        right_halo, left_halo = halos
        self.halo_sizes = (n_left, n_right)
        return left_halo, right_halo

    def update_halo(self, P, fields):
        """Refresh exactly `fields` of the halo copies from their owners (positions unchanged)."""
        if self.size == 1 or not fields:
            return
        i0, i1 = self._layout
        nl, nr = self.halo_sizes
        fields = tuple(fields)
        for sl, dest, src, dst in ((self._send[0], self.left, self.right, slice(i1, i1 + nr)),
                                   (self._send[1], self.right, self.left, slice(0, nl))):
            rows = slice(sl.start + i0, sl.stop + i0) if dest >= 0 else slice(0, 0)  # owned -> local indices
            buf = pack(P, fields, rows)
            got = self.comm.shift(buf, dest, src, (dst.stop - dst.start) if src >= 0 else 0)
            if src >= 0:
                unpack(got, fields, P, dst)
            if dest >= 0:
                self.halo_bytes += buf.nbytes
        self.halo_updates += 1

    # --- load balance ---------------------------------------------------------------------
    def imbalance(self, n_owned: int) -> float:
        counts = self.comm.allgather_int(n_owned)
        return float(counts.max() / max(counts.min(), 1))

    def rebalance(self, owned: Particles):
        """Move strip edges so each rank holds about the same number of particles; counted
        only when the edges actually move (column granularity may not allow better)."""
        cx, _ = self.columns(owned)
        counts = self.comm.sum_int_array(np.bincount(cx, minlength=self.grid.ncx))
        edges = balanced_edges(counts, self.size)
        moved = not np.array_equal(edges, self.edges)
        if moved:
            self.edges = edges
            self.rebalances += 1
        return self.redistribute(owned, rebalancing=moved)
