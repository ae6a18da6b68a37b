"""Speed profiles to the junction: a QP over a horizon, with a convex quadratic fuel surrogate.

Per coordinated vehicle: N steps of dt = T/N (T the time left to its planned junction passage),
double-integrator dynamics with piecewise-constant acceleration, v_min <= v <= V̂f, acceleration
and jerk limits, and a hard terminal condition: at T the vehicle is exactly at the junction, at the
junction speed. The stage cost is a convex quadratic fit of the FuelModel rate (:class:`FuelSurrogate`).

Variables are normalised so that the constraint matrix does not depend on dt: velocity increments
u_k = a_k·dt and positions s_k = p_k/dt give v_{k+1} = v_k + u_k and s_{k+1} = s_k + v_k + u_k/2
exactly. Only the bounds (l, u), the linear cost q and the cost matrix values P change between
solves, so one OSQP object is set up once and updated in place (:class:`SpeedProfileQP`, warm
started, polished so that active constraints hold exactly). :class:`CvxpySpeedProfileQP` is the same
problem written in cvxpy with DPP parameters, compiled once; it exists to measure the two side by side.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sp
from scipy.optimize import minimize_scalar

from platoonopt.controllers.maneuver import ramp_fuel_g
from platoonopt.errors import check_range


@dataclass(frozen=True)
class ProfileLimits:
    """Bounds of a speed profile: speed (m/s), acceleration and deceleration (m/s², both > 0), jerk."""

    v_min_mps: float
    v_cap_mps: float
    accel_mps2: float
    decel_mps2: float
    jerk_mps3: float = 1.0

    def __post_init__(self) -> None:
        check_range("v_min_mps", self.v_min_mps, 0, None)
        check_range("v_cap_mps", self.v_cap_mps, self.v_min_mps, None, lo_open=True)
        for name in ("accel_mps2", "decel_mps2", "jerk_mps3"):
            check_range(name, getattr(self, name), 0, None, lo_open=True)


@dataclass(frozen=True)
class FuelSurrogate:
    """Convex quadratic g(v, a) = r0 + rv·v + ra·a + ½(hvv·v² + 2·hva·v·a + haa·a²) in mg/s.

    Fitted by least squares to ``FuelModel.rate_mg_s`` (clamp and coasting cut included) on a grid of
    the operating box, with the Hessian constrained positive semidefinite: if the unconstrained fit
    is not convex the optimum lies on the boundary det H = 0, i.e. H = λ·w·wᵀ with w = (cos φ, sin φ);
    for each φ the fit is linear in (r0, rv, ra, λ >= 0), and φ is found by a scan plus a bounded
    1-D refinement, so the fit is the global PSD-constrained optimum; then a small ridge makes the
    QP strictly convex. ``r0`` carries the c0 time term (a constant for a fixed arrival time).
    Any :class:`~platoonopt.consumption.CostModel` can be fitted (its ``cost_rate_milli_s``): for the
    electric truck the ``_mg_s`` values are mWh/s.
    """

    r0: float
    rv: float
    ra: float
    hvv: float
    hva: float
    haa: float
    rmse_mg_s: float
    max_abs_err_mg_s: float
    mean_rate_mg_s: float

    def rate_mg_s(self, v_mps: np.ndarray, a_mps2: np.ndarray) -> np.ndarray:
        v, a = np.asarray(v_mps, dtype=float), np.asarray(a_mps2, dtype=float)
        return (
            self.r0
            + self.rv * v
            + self.ra * a
            + 0.5 * (self.hvv * v * v + 2 * self.hva * v * a + self.haa * a * a)
        )

    @classmethod
    def fit(
        cls, fuel_model: object, limits: ProfileLimits, n_v: int = 41, n_a: int = 41, ridge: float = 0.01
    ) -> FuelSurrogate:
        v, a = np.meshgrid(
            np.linspace(limits.v_min_mps, limits.v_cap_mps, n_v),
            np.linspace(-limits.decel_mps2, limits.accel_mps2, n_a),
        )
        v, a = v.ravel(), a.ravel()
        f = np.asarray(fuel_model.cost_rate_milli_s(v, a), dtype=float)  # type: ignore[attr-defined]
        lin = np.column_stack([np.ones_like(v), v, a])
        full = np.column_stack([lin, 0.5 * v * v, v * a, 0.5 * a * a])
        c = np.linalg.lstsq(full, f, rcond=None)[0]
        hvv, hva, haa = c[3], c[4], c[5]
        if not (hvv >= 0 and haa >= 0 and hvv * haa >= hva * hva):

            def rank_one(phi: float) -> tuple[float, np.ndarray]:
                z = 0.5 * (np.cos(phi) * v + np.sin(phi) * a) ** 2
                sol = np.linalg.lstsq(np.column_stack([lin, z]), f, rcond=None)[0]
                if sol[3] < 0:
                    sol = np.append(np.linalg.lstsq(lin, f, rcond=None)[0], 0.0)
                res = np.column_stack([lin, z]) @ sol - f
                return float(res @ res), sol

            phis = np.linspace(0.0, np.pi, 721)
            k = int(np.argmin([rank_one(p)[0] for p in phis]))
            lo, hi = phis[max(k - 1, 0)], phis[min(k + 1, len(phis) - 1)]
            phi = float(minimize_scalar(lambda p: rank_one(p)[0], bounds=(lo, hi), method="bounded").x)
            sol = rank_one(phi)[1]
            w = np.array([np.cos(phi), np.sin(phi)])
            h = sol[3] * np.outer(w, w)
            c = np.array([sol[0], sol[1], sol[2], h[0, 0], h[0, 1], h[1, 1]])
        # A small ridge makes the optimum unique (a rank-one H is flat across its null direction):
        # ``ridge`` times H's largest curvature over the box, added equally in box-normalised units.
        dv, da = limits.v_cap_mps - limits.v_min_mps, limits.accel_mps2 + limits.decel_mps2
        scaled = np.array([[c[3] * dv * dv, c[4] * dv * da], [c[4] * dv * da, c[5] * da * da]])
        top = float(np.max(np.linalg.eigvalsh(scaled)))
        c[3] += ridge * top / (dv * dv)
        c[5] += ridge * top / (da * da)
        err = full @ c - f
        return cls(
            *map(float, c), float(np.sqrt(np.mean(err**2))), float(np.max(np.abs(err))), float(np.mean(f))
        )

    def factor(self) -> np.ndarray:
        """Lᵀ (2x2, upper) with H = L·Lᵀ, for writing the quadratic as a sum of squares."""
        h = np.array([[self.hvv, self.hva], [self.hva, self.haa]])
        w, q = np.linalg.eigh(h)
        return (q * np.sqrt(np.maximum(w, 0.0))).T


@dataclass(frozen=True, eq=False)
class SpeedProfile:
    """A planned profile from now: ``time_s``/``position_m``/``speed_mps`` at N+1 knots, N accelerations."""

    time_s: np.ndarray
    position_m: np.ndarray
    speed_mps: np.ndarray
    accel_mps2: np.ndarray
    status: str
    solve_time_s: float

    @property
    def ok(self) -> bool:
        return self.status == "solved"

    def speed_at(self, t_s: float) -> float:
        """Speed at ``t_s`` after now (exact: speed is piecewise linear)."""
        return float(np.interp(t_s, self.time_s, self.speed_mps))

    def fuel_g(self, fuel_model: object) -> float:
        """Fuel (g) of the continuous profile under ``fuel_model`` (exact per step, cuts included)."""
        dt = np.diff(self.time_s)
        return float(np.sum(ramp_fuel_g(fuel_model, self.speed_mps[:-1], self.accel_mps2, dt)))


class SpeedProfileQP:
    """The speed-profile QP as one persistent OSQP object (set up once, updated in place per solve)."""

    def __init__(
        self, surrogate: FuelSurrogate, limits: ProfileLimits, n_steps: int = 40, eps: float = 1e-4
    ) -> None:
        check_range("n_steps", n_steps, 2, 2000)
        self.surrogate, self.limits, self.n = surrogate, limits, int(n_steps)
        n = self.n
        self._iv, self._iu, self._is = np.arange(n), n + np.arange(n), 2 * n + np.arange(n)
        rows, cols, vals = [], [], []
        r = 0
        for k in range(n):  # v_{k+1} - v_k - u_k = (v_0 if k == 0)
            rows += [r, r]
            cols += [self._iv[k], self._iu[k]]
            vals += [1.0, -1.0]
            if k > 0:
                rows.append(r)
                cols.append(self._iv[k - 1])
                vals.append(-1.0)
            r += 1
        for k in range(n):  # s_{k+1} - s_k - v_k - u_k/2 = (v_0 if k == 0)
            rows += [r, r]
            cols += [self._is[k], self._iu[k]]
            vals += [1.0, -0.5]
            if k > 0:
                rows += [r, r]
                cols += [self._is[k - 1], self._iv[k - 1]]
                vals += [-1.0, -1.0]
            r += 1
        for j in range(3 * n):  # variable bounds
            rows.append(r)
            cols.append(j)
            vals.append(1.0)
            r += 1
        for k in range(n - 1):  # jerk: u_{k+1} - u_k
            rows += [r, r]
            cols += [self._iu[k + 1], self._iu[k]]
            vals += [1.0, -1.0]
            r += 1
        self._m = r
        self._warm: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._cold = (np.zeros(3 * n), np.zeros(r))
        self._A = sp.csc_matrix((vals, (rows, cols)), shape=(r, 3 * n))
        p0 = self._p_matrix(1.0)
        self._solver = osqp.OSQP()
        l0, u0 = self._bounds(100.0, 10.0, 10.0, 10.0)
        self._solver.setup(
            p0,
            self._q(1.0, 10.0),
            self._A,
            l0,
            u0,
            verbose=False,
            polishing=True,
            eps_abs=eps,
            eps_rel=eps,
            max_iter=4000,
            warm_starting=True,
        )

    def _p_matrix(self, dt: float) -> sp.csc_matrix:
        """Upper triangle of P; its ``data`` order is fixed, each entry one of three kinds."""
        n = self.n
        rows, cols, kinds = [], [], []
        for k in range(n):
            rows.append(self._iu[k])
            cols.append(self._iu[k])
            kinds.append(0)  # haa / dt on u_k
            if k >= 1:  # v_k is variable index k-1
                rows += [self._iv[k - 1], self._iv[k - 1]]
                cols += [self._iv[k - 1], self._iu[k]]
                kinds += [1, 2]  # hvv * dt on v_k, hva on (v_k, u_k)
        p = sp.coo_matrix((np.asarray(kinds, dtype=float) + 1.0, (rows, cols)), shape=(3 * n, 3 * n)).tocsc()
        p.sort_indices()
        self._p_kind = p.data.astype(int) - 1
        p.data = self._p_values(dt)
        return p

    def _p_values(self, dt: float) -> np.ndarray:
        s = self.surrogate
        return np.array([s.haa / dt, s.hvv * dt, s.hva])[self._p_kind] / 1000.0

    def _q(self, dt: float, v0: float) -> np.ndarray:
        s = self.surrogate
        q = np.zeros(3 * self.n)
        q[self._iu] = s.ra / 1000.0
        q[self._iv[:-1]] = s.rv * dt / 1000.0
        q[self._iu[0]] += s.hva * v0 / 1000.0
        return q

    def _bounds(
        self, dist_m: float, duration_s: float, v0: float, v_end: float
    ) -> tuple[np.ndarray, np.ndarray]:
        lim, n = self.limits, self.n
        dt = duration_s / n
        lo, hi = np.zeros(self._m), np.zeros(self._m)
        lo[0] = hi[0] = v0
        lo[n] = hi[n] = v0
        b = 2 * n
        lo[b + self._iv] = min(lim.v_min_mps, v0)
        hi[b + self._iv] = max(lim.v_cap_mps, v0)
        lo[b + self._iv[-1]] = hi[b + self._iv[-1]] = v_end
        lo[b + self._iu] = -lim.decel_mps2 * dt
        hi[b + self._iu] = lim.accel_mps2 * dt
        lo[b + self._is] = 0.0
        hi[b + self._is] = np.inf
        lo[b + self._is[-1]] = hi[b + self._is[-1]] = dist_m / dt
        j = b + 3 * n
        lo[j:] = -lim.jerk_mps3 * dt * dt
        hi[j:] = lim.jerk_mps3 * dt * dt
        return lo, hi

    def solve(
        self, dist_m: float, duration_s: float, speed_mps: float, end_speed_mps: float, key: str | None = None
    ) -> SpeedProfile:
        """Plan ``dist_m`` in exactly ``duration_s``, from ``speed_mps`` to ``end_speed_mps``.

        With ``key`` (a vehicle id) the solve is warm-started from that key's previous solution, so
        one object serves many vehicles in a receding horizon; :meth:`forget` drops a key.
        """
        start = time.perf_counter()
        dt = duration_s / self.n
        lo, hi = self._bounds(dist_m, duration_s, speed_mps, end_speed_mps)
        self._solver.update(Px=self._p_values(dt), q=self._q(dt, speed_mps), l=lo, u=hi)
        x0, y0 = self._warm.get(key, self._cold) if key is not None else self._cold
        self._solver.warm_start(x=x0, y=y0)  # never from another problem's (or a failed) iterate
        res = self._solver.solve(raise_error=False)
        if key is not None and res.info.status == "solved":
            self._warm[key] = (res.x.copy(), res.y.copy())
        elapsed = time.perf_counter() - start
        return _profile(res.x, res.info.status, dt, self.n, speed_mps, elapsed)

    def forget(self, key: str) -> None:
        self._warm.pop(key, None)


def _profile(x: np.ndarray | None, status: str, dt: float, n: int, v0: float, elapsed: float) -> SpeedProfile:
    t = dt * np.arange(n + 1)
    if x is None or status != "solved" or not np.all(np.isfinite(x)):
        nan = np.full(n + 1, np.nan)
        return SpeedProfile(t, nan, nan, nan[:-1], str(status), elapsed)
    v = np.concatenate([[v0], x[:n]])
    u = x[n : 2 * n]
    s = np.concatenate([[0.0], x[2 * n :]])
    return SpeedProfile(t, s * dt, v, u / dt, "solved", elapsed)


class CvxpySpeedProfileQP:
    """The same QP in cvxpy with DPP parameters (compiled on the first solve, then reused)."""

    def __init__(
        self, surrogate: FuelSurrogate, limits: ProfileLimits, n_steps: int = 40, eps: float = 1e-6
    ) -> None:
        import cvxpy as cp

        self.surrogate, self.limits, self.n, self._eps = surrogate, limits, int(n_steps), eps
        n, s = self.n, surrogate
        lt = surrogate.factor()
        self._v, self._u, self._s = cp.Variable(n), cp.Variable(n), cp.Variable(n)
        names = (
            "v0",
            "v0_sdt",
            "sdt",
            "isdt",
            "dt_rv",
            "s_end",
            "v_end",
            "u_lo",
            "u_hi",
            "j_max",
            "v_lo",
            "v_hi",
        )
        self._p = {k: cp.Parameter(nonneg=k in ("sdt", "isdt")) for k in names}
        p = self._p
        v_prev = cp.hstack([p["v0"], self._v[:-1]])
        vs_prev = cp.hstack([p["v0_sdt"], p["sdt"] * self._v[:-1]])
        us = p["isdt"] * self._u
        w1 = lt[0, 0] * vs_prev + lt[0, 1] * us
        w2 = lt[1, 0] * vs_prev + lt[1, 1] * us
        cost = 0.5 * cp.sum_squares(w1) + 0.5 * cp.sum_squares(w2) + p["dt_rv"] * cp.sum(self._v[:-1])
        cost = (cost + s.ra * cp.sum(self._u)) / 1000.0
        s_prev = cp.hstack([0.0, self._s[:-1]])
        cons = [
            self._v == v_prev + self._u,
            self._s == s_prev + v_prev + 0.5 * self._u,
            self._v[:-1] >= p["v_lo"],
            self._v[:-1] <= p["v_hi"],
            self._v[-1] == p["v_end"],
            self._u >= p["u_lo"],
            self._u <= p["u_hi"],
            self._s[-1] == p["s_end"],
            cp.abs(cp.diff(self._u)) <= p["j_max"],
        ]
        self._problem = cp.Problem(cp.Minimize(cost), cons)
        assert self._problem.is_dpp()

    def solve(self, dist_m: float, duration_s: float, speed_mps: float, end_speed_mps: float) -> SpeedProfile:
        import cvxpy as cp

        start = time.perf_counter()
        lim, n, p = self.limits, self.n, self._p
        dt = duration_s / n
        values = {
            "v0": speed_mps,
            "v0_sdt": speed_mps * np.sqrt(dt),
            "sdt": np.sqrt(dt),
            "isdt": 1 / np.sqrt(dt),
            "dt_rv": dt * self.surrogate.rv,
            "s_end": dist_m / dt,
            "v_end": end_speed_mps,
            "u_lo": -lim.decel_mps2 * dt,
            "u_hi": lim.accel_mps2 * dt,
            "j_max": lim.jerk_mps3 * dt * dt,
            "v_lo": min(lim.v_min_mps, speed_mps),
            "v_hi": max(lim.v_cap_mps, speed_mps),
        }
        for k, val in values.items():
            p[k].value = float(val)
        try:
            self._problem.solve(
                solver=cp.OSQP, warm_start=True, polishing=True, eps_abs=self._eps, eps_rel=self._eps
            )
            status = "solved" if self._problem.status == cp.OPTIMAL else str(self._problem.status)
        except cp.error.SolverError as exc:
            status = f"solver error: {exc}"
        elapsed = time.perf_counter() - start
        if status != "solved":
            return _profile(None, status, dt, n, speed_mps, elapsed)
        x = np.concatenate([self._v.value, self._u.value, self._s.value])
        return _profile(x, status, dt, n, speed_mps, elapsed)
