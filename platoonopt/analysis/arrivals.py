"""Poisson arrivals at a junction: how threshold platoons chain, and their expected fuel per vehicle.

The paper's threshold rule is analysed for one leader-follower pair. With CAVs arriving as a Poisson
process, headways below r chain vehicles into longer platoons in which every trailing member targets
the platoon leader's arrival, so its effective headway is the sum of the gaps back to the leader.
This module computes the resulting expected cost exactly up to a deterministic quadrature (no Monte
Carlo), for any per-member cost function; :mod:`platoonopt.analysis.increments` supplies the paper's ΔTC.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

#: c(s, k): cost (g) of the k-th trailing member at total headway s (s) behind its platoon leader.
MemberCost = Callable[[np.ndarray, int], np.ndarray]


def expected_cost_per_vehicle_g(
    threshold_s: float,
    rate_per_s: float,
    member_cost_g: MemberCost,
    max_size: int,
    t0_s: float,
    points: int = 200,
) -> float:
    """Expected cost per vehicle (g) of threshold r = ``threshold_s`` for Poisson arrivals of rate
    λ = ``rate_per_s``; extends the paper's single-pair analysis.

    ``member_cost_g(s, k)`` is the cost of the k-th trailing member at total headway s behind its
    platoon leader. Headways of ``t0_s`` (D1/V0) or more never join: the previous leader is past.
    Renewal-reward: (Σ_k ∫ c(s, k)·λ^k·e^(−λs)·g_k(s) ds) / E[size], E[size] = Σ_{k<max} p^k,
    p = 1 − e^(−λr); g_1 = 1 on [0, r], g_{k+1}(s) = ∫_{s−r}^{s} g_k, on a grid of ``points`` steps per r.
    """
    r = min(threshold_s, t0_s)  # a headway of D1/V0 or more leaves the previous leader alone
    lam = rate_per_s
    if r <= 0:
        return 0.0
    p = -math.expm1(-lam * r)
    step = r / points
    ks, pk = [], 1.0  # the positions reached before the chain's probability falls below 1e-15
    for k in range(1, max_size):
        ks.append(k)
        pk *= p
        if pk < 1e-15:
            break
    grids = [np.arange(points * k + 1) * step for k in ks]  # g_k lives on [0, k·r]
    costs = member_costs(member_cost_g, grids, ks)
    g = np.ones(points + 1)  # g_1 on the grid s = 0, step, ..., r
    numerator, size, pk = 0.0, 1.0, 1.0
    for k in range(1, max_size):
        pk *= p
        size += pk
        s = grids[k - 1]
        y = costs[k - 1] * lam**k * np.exp(-lam * s) * g
        numerator += float(np.sum(0.5 * (y[1:] + y[:-1])) * step)
        if pk < 1e-15:
            break
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * step), np.full(points, np.nan)])
        cum[g.size :] = cum[g.size - 1]
        shifted = np.concatenate([np.zeros(points), cum[:-points]])
        g = cum - shifted  # g_{k+1}(s) = ∫_{s−r}^{s} g_k
    return numerator / size


def member_costs(
    member_cost_g: MemberCost, grids: Sequence[np.ndarray], ks: Sequence[int]
) -> list[np.ndarray]:
    """``[c(s, k) for s, k in zip(grids, ks)]``, in one evaluation when the cost offers one.

    A member cost may carry ``many(grids, ks)``, which returns the same list (element by element the
    same floats: each result depends on its own headway and position only) from a single pass over
    all the headways, which is much cheaper than one pass per position on grids of this size.
    """
    many = getattr(member_cost_g, "many", None)
    if many is None or not grids:
        return [member_cost_g(s, k) for s, k in zip(grids, ks, strict=True)]
    return many(grids, ks)


def positionwise_cost(
    cost_at: Callable[[np.ndarray, tuple], np.ndarray], position: Callable[[int], tuple]
) -> MemberCost:
    """c(s, k) = ``cost_at(s, position(k))``, with the ``many`` of :func:`member_costs`.

    ``position(k)`` is a tuple of the floats the cost takes from k; ``cost_at`` must compute each
    headway's cost from that headway and those values alone (element by element), so that ``many``
    can call it once on all grids with the values repeated per headway and get the same floats.
    """

    def cost(s: np.ndarray, k: int) -> np.ndarray:
        return cost_at(np.asarray(s, dtype=float), position(k))

    def many(grids: Sequence[np.ndarray], ks: Sequence[int]) -> list[np.ndarray]:
        s = np.concatenate([np.asarray(g, dtype=float).ravel() for g in grids])
        values = [position(k) for k in ks]
        columns = tuple(
            np.concatenate(
                [np.full(np.size(g), v[i], dtype=float) for g, v in zip(grids, values, strict=True)]
            )
            for i in range(len(values[0]))
        )
        return split_like(cost_at(s, columns), grids)

    cost.many = many  # type: ignore[attr-defined]
    return cost


def split_like(values: np.ndarray, grids: Sequence[np.ndarray]) -> list[np.ndarray]:
    """``values`` (all grids' headways, concatenated) cut back into one array per grid."""
    ends = np.cumsum([np.size(s) for s in grids])
    return [values[end - np.size(s) : end].reshape(np.shape(s)) for s, end in zip(grids, ends, strict=True)]


def expected_cost_fn(
    rate_per_s: float, member_cost_g: MemberCost, max_size: int, t0_s: float
) -> Callable[[float], float]:
    """r -> :func:`expected_cost_per_vehicle_g` (r, ...), computed once for each distinct min(r, t0_s):
    a threshold of ``t0_s`` or more costs what ``t0_s`` does, so a search past it repeats no work."""
    memo: dict[float, float] = {}

    def expected(threshold_s: float) -> float:
        r = min(threshold_s, t0_s)
        if r not in memo:
            memo[r] = expected_cost_per_vehicle_g(r, rate_per_s, member_cost_g, max_size, t0_s)
        return memo[r]

    return expected


class SharedScanCost:
    """``member_cost_g`` that keeps the first ``size`` results it computes, by (k, s).

    Searches of one member cost at several arrival rates evaluate the same headway grids in their
    81-point scans (the grid depends on r, not on λ), so all but the first reuse the first's costs.
    Each call returns a copy: the kept arrays are never handed out.
    """

    def __init__(self, member_cost_g: MemberCost, size: int = 1024) -> None:
        self.member_cost_g = member_cost_g
        self.size = size
        self._kept: dict[tuple[int, tuple[int, ...], bytes], np.ndarray] = {}

    def many(self, grids: Sequence[np.ndarray], ks: Sequence[int]) -> list[np.ndarray]:
        """:func:`member_costs` of the wrapped cost, through what is kept."""
        arrays = [np.asarray(s, dtype=float) for s in grids]
        keys = [(k, s.shape, s.tobytes()) for s, k in zip(arrays, ks, strict=True)]
        missing = [i for i, key in enumerate(keys) if key not in self._kept]
        costs = member_costs(self.member_cost_g, [arrays[i] for i in missing], [ks[i] for i in missing])
        fresh = dict(zip(missing, costs, strict=True))
        out = []
        for i, key in enumerate(keys):
            if i in fresh and len(self._kept) < self.size:
                self._kept[key] = fresh[i]
            out.append(self._kept[key].copy() if key in self._kept else fresh[i])
        return out

    def __call__(self, s_s: np.ndarray, k: int) -> np.ndarray:
        s = np.asarray(s_s, dtype=float)
        key = (k, s.shape, s.tobytes())
        kept = self._kept.get(key)
        if kept is None:
            kept = self.member_cost_g(s, k)
            if len(self._kept) >= self.size:
                return kept
            self._kept[key] = kept
        return kept.copy()


def shared_scan_cost(key: tuple, member_cost_g: MemberCost, memo: dict | None) -> MemberCost:
    """The :class:`SharedScanCost` of the member cost named ``key`` (hashable: the cost model and every
    input the cost depends on) in the caller's ``memo``, ``member_cost_g`` wrapped the first time.
    No memo, or an unhashable key (a cost model that cannot be hashed), gives ``member_cost_g``."""
    if memo is None:
        return member_cost_g
    try:
        shared = memo.get(key)
    except TypeError:
        return member_cost_g
    if shared is None:
        shared = memo[key] = SharedScanCost(member_cost_g)
    return shared


def minimize_on_interval(
    fn: Callable[[float], float], hi_s: float, candidates: Sequence[float] = ()
) -> tuple[float, float]:
    """``(r, fn(r))`` minimizing ``fn`` on [0, ``hi_s``]: 81-point scan, then golden section.

    ``candidates`` (clipped to the interval) are evaluated as well; ties go to the smaller r.
    """
    if hi_s <= 0:
        return 0.0, 0.0
    extra = sorted({min(max(float(c), 0.0), hi_s) for c in candidates})
    grid = np.unique(np.concatenate([np.linspace(0.0, hi_s, 81), extra]))
    values = np.array([fn(float(r)) for r in grid])
    i = int(np.argmin(values))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    best_r, best = float(grid[i]), float(values[i])
    inv_phi = (math.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - inv_phi * (hi - lo), lo + inv_phi * (hi - lo)
    f1, f2 = fn(x1), fn(x2)
    for _ in range(40):
        if f1 <= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - inv_phi * (hi - lo)
            f1 = fn(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + inv_phi * (hi - lo)
            f2 = fn(x2)
    for x, f in ((x1, f1), (x2, f2)):
        if f < best:
            best_r, best = float(x), float(f)
    return best_r, best
