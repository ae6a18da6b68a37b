"""The pairing's dynamic programme: the optimal partition of a FIFO order into platoons on a time grid.

:func:`solve_grid` solves a :class:`~platoonopt.controllers.pairing.PairingGrid` (every role of every
vehicle priced at every grid time) exactly; :mod:`platoonopt.controllers.pairing` builds the grid and
turns the blocks into planned platoons.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from platoonopt.controllers.pairing import PairingGrid

__all__ = ["InfeasiblePairing", "solve_grid"]


class InfeasiblePairing(RuntimeError):
    """No assignment satisfies every vehicle's window and the FIFO order."""


def solve_grid(grid: PairingGrid, max_platoon_size: int) -> list[tuple[int, int, int]]:
    """Exact DP over contiguous blocks; returns blocks as (first index, size, leader grid index).

    ``best[j][t]``: least cost of placing vehicles 0..j-1 with vehicle j-1 passing at grid time t.
    A block j..j+m-1 with leader at t puts member k at t + k·gap_steps; it may follow a placement
    of 0..j-1 whose last passage is at or before t (prefix minimum of ``best[j]``). A vehicle with a
    tail (``weight`` > 1) takes that many places in its platoon and in the train: the next member
    passes ``weight``·gap_steps after it, the next block's leader no earlier than its tail.

    The blocks are grown one vehicle at a time: when vehicle i is placed, each open block (led by
    an earlier vehicle, i its last member) holds two rows by i's passage time, the prefix cost
    before its leader and the block's cost so far, so every block ending at i is priced by a few
    whole-array operations. A block that is infinite everywhere stays so as it grows, and is
    dropped. Ties go to the block with the earliest leader, as in a scan over leaders in order.

    The open blocks' rows live in two buffers wider than the grid, one row per block in the order
    their leaders were placed; the grid is a window into them that moves one step to the left as
    each vehicle is placed, so growing every block moves no data. A block that can take no more
    members is set to +inf (it then never wins), which gives the same plan as dropping it.
    """
    n, g = grid.single.shape
    gs = grid.gap_steps
    w = grid.weights()
    best = np.full((n + 1, g), np.inf)
    size_at = np.zeros((n + 1, g), dtype=int)
    lead_at = np.zeros((n + 1, g), dtype=int)
    prefix_arg = np.zeros((n + 1, g), dtype=int)
    cols = np.arange(g)
    steps = [gs] + [int(w[i - 1]) * gs for i in range(1, n)]  # i passes this long after i - 1's passage
    pos = sum(steps)  # buffer column of grid time 0 before the first vehicle is placed
    # open blocks, one row each in leader order: prefix cost, block cost, members after the leader,
    # places taken, size cap, grid steps from the leader to the last member, whether it still grows
    avail_buf = np.full((n, g + pos), np.inf)
    block_buf = np.full((n, g + pos), np.inf)
    ks = np.zeros(n, dtype=int)
    used = np.zeros(n, dtype=int)
    room = np.zeros(n, dtype=int)
    offs = np.zeros(n, dtype=int)
    open_ = np.zeros(n, dtype=bool)
    lo = hi = 0  # rows lo..hi-1 hold the blocks that may still be open
    valid = (0, 0)  # buffer columns outside which every open row is +inf
    inf_row = np.full(g, np.inf)
    for i in range(n):
        step = steps[i]
        pos -= step  # every open block moves ``step`` later
        if i == 0:
            avail = np.zeros(g)
        else:
            tail_steps = (int(w[i - 1]) - 1) * gs  # a new block starts after i - 1's tail
            last = _shifted(best[i][None, :], tail_steps)[0]
            avail = np.minimum.accumulate(last)
            idx = np.where(last == avail, cols, 0)
            prefix_arg[i] = np.maximum.accumulate(idx) - tail_steps
        alone = grid.ahead[i] + w[i] <= max_platoon_size
        single = avail + grid.single[i] if alone else inf_row
        # i's costs are finite only within a window of the grid: every block ending at i is +inf outside it
        finite = np.isfinite(grid.member[i])
        if alone:
            finite |= np.isfinite(grid.single[i])
        a = int(finite.argmax())  # the first and one past the last finite time (0, 0: none)
        a, b = (a, g - int(finite[::-1].argmax())) if finite[a] else (0, 0)
        if lo < hi:
            # every open block grows by vehicle i, behind its previous last member and that one's tail
            grow = open_[lo:hi] & (used[lo:hi] + w[i] <= room[lo:hi])
            if not grow.all():
                for r in lo + np.flatnonzero(~grow):
                    open_[r] = False
                    block_buf[r] = np.inf
                while lo < hi and not open_[lo]:
                    lo += 1
                grow = open_[lo:hi]
            ks[lo:hi] += grow
            used[lo:hi] += grow * int(w[i])
            offs[lo:hi] += grow * step
        value, k, off = single[a:b], 0, 0
        if lo < hi:
            rows = slice(lo, hi)
            if valid[0] < pos + a:
                block_buf[rows, valid[0] : pos + a] = np.inf
            if valid[1] > pos + b:
                block_buf[rows, max(pos + b, valid[0]) : valid[1]] = np.inf
            valid = (pos + a, pos + b)
            if a < b:
                block_k = block_buf[rows, pos + a : pos + b]
                block_k += grid.member[i, a:b]
                if grid.first_follow is not None:  # a first follower also earns its leader's saving
                    follow = np.full(hi - lo, grid.follow[i])
                    follow[(ks[rows] == 1) & (room[rows] == max_platoon_size)] = grid.first_follow[i]
                    block_k += follow[:, None]
                else:
                    block_k += grid.follow[i]
                block_cost = avail_buf[rows, pos + a : pos + b] + block_k
                # candidates for best[i + 1]: the blocks ending at i (earliest leader first), then i alone
                pick = np.argmin(block_cost, axis=0)
                block_value = block_cost[pick, cols[: b - a]]
                use_block = block_value <= value
                value = np.where(use_block, block_value, value)
                k = np.where(use_block, ks[lo + pick], 0)
                off = np.where(use_block, offs[lo + pick], 0)
        # size and leader of the best block ending at i (read back only where ``best`` is finite)
        best[i + 1, a:b] = value
        size_at[i + 1, a:b] = k + 1
        lead_at[i + 1, a:b] = cols[a:b] - off
        # i opens a block of its own (led by i), if it may have followers
        cap = max_platoon_size - int(grid.ahead[i])
        if cap >= w[i] + 1:
            avail_buf[hi, pos : pos + g] = avail
            block_buf[hi, pos : pos + g] = grid.lead[i]
            ks[hi], used[hi], room[hi], offs[hi], open_[hi] = 0, w[i], cap, 0, True
            valid = (min(valid[0], pos), pos + g) if lo < hi else (pos, pos + g)
            hi += 1
    if not np.isfinite(best[n]).any():
        raise InfeasiblePairing(f"no FIFO-feasible plan for {n} vehicles")
    blocks: list[tuple[int, int, int]] = []
    j, t = n, int(np.argmin(best[n]))
    while j > 0:
        m, lead_t = int(size_at[j, t]), int(lead_at[j, t])
        blocks.append((j - m, m, lead_t))
        j -= m
        if j > 0:
            t = int(prefix_arg[j, lead_t])
    return blocks[::-1]


def _shifted(rows: np.ndarray, steps: int) -> np.ndarray:
    """``rows`` moved ``steps`` grid steps later (+inf where nothing moves in)."""
    if steps == 0:
        return rows
    out = np.full(rows.shape, np.inf)
    out[:, steps:] = rows[:, :-steps]
    return out
