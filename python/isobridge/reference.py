"""A pure-NumPy, vectorized implementation of the same model: the reference for the Rust core.

It integrates the same equations (see ``docs/MODEL.md``) with the same RK4 step, actuator delay line,
in-loop acceleration feedback (with the delay-0 algebraic loop solved) and optional lag, for N
environments at once, each with its own record, friction and delay. It exists for two reasons: the
tests cross-check the Rust physics against it, and the benchmark measures what a user would get
without Rust. It is written for clarity and reasonable NumPy speed (whole-array operations, no
Python loop over environments), not to mirror the Rust code line by line. It has no sensor noise.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from .motions import Motion
from .params import G, make_params


class NumpyBridgeBatch:
    """N bridges stepped together, one control period per :meth:`step`.

    ``params`` is one parameter dict per environment (physics and control steps must be shared);
    ``gain_kg`` the in-loop acceleration-feedback gain per environment (0 = none).
    """

    def __init__(self, params: Sequence[Mapping[str, float]], motions: Sequence[Motion], gain_kg: Sequence[float] | float = 0.0,
                 n_pending: int = 5, vel_scale: float = 0.5, delay_scale: float = 0.1):
        ps = [make_params(p) for p in params]
        n = len(ps)
        if n == 0 or len(motions) != n:
            raise ValueError(f"need one motion per parameter set, got {len(motions)} motions for {n} sets")
        for key in ("physics_dt_s", "control_dt_s"):
            if len({p[key] for p in ps}) != 1:
                raise ValueError(f"`{key}` must be the same for every environment")
        col = lambda k: np.array([p[k] for p in ps])  # noqa: E731
        self.n = n
        self.dt = ps[0]["physics_dt_s"]
        self.n_sub = int(round(ps[0]["control_dt_s"] / self.dt))
        mass = col("weight_n") / G
        omega = 2 * np.pi / col("period_s")
        theta = np.radians(col("incline_deg"))
        self.mass, self.inv_mass = mass, 1.0 / mass
        self.k = mass * omega**2
        self.c = 2 * col("damping_ratio") * omega * mass
        self.normal = col("weight_n") * np.cos(theta)
        self.incline = col("weight_n") * np.sin(theta)
        self.fmax, self.df, self.rate = col("fmax"), col("df"), col("friction_rate_s_per_m")
        self.inv_y, self.gamma, self.beta = 1.0 / col("wen_y_m"), col("wen_gamma"), col("wen_beta")
        self.limit = col("force_limit_n")
        lag = col("actuator_lag_s")
        self.has_lag = lag > 0
        self.inv_lag = np.where(self.has_lag, 1.0 / np.where(self.has_lag, lag, 1.0), 0.0)
        self.weight, self.stroke = col("weight_n"), col("stroke_limit_m")
        self.gain = np.broadcast_to(np.asarray(gain_kg, dtype=float), (n,)).copy()
        self.n_delay = np.rint(col("delay_s") / self.dt).astype(np.int64)
        self.delay_s = self.n_delay * self.dt
        # Records padded with zeros: past the end the table is at rest, as in the Rust core.
        npts = np.array([m.accel.size for m in motions])
        self.rec = np.zeros((n, npts.max() + 2))
        for i, m in enumerate(motions):
            self.rec[i, : m.accel.size] = m.accel
        self.samples_per_step = self.dt / np.array([m.dt for m in motions])
        total = np.array([m.duration for m in motions]) + col("tail_s")
        self.n_steps = np.maximum(np.ceil(total / ps[0]["control_dt_s"] - 1e-9), 1).astype(np.int64)
        # State and histories.
        self.x = np.zeros(n)
        self.v = np.zeros(n)
        self.y = np.zeros(n)
        self.f = np.zeros(n)
        self.energy = np.zeros((4, n))  # input, friction, damping, control
        width = int(self.n_delay.max()) + 2
        self.ext_hist = np.zeros((n, width))  # commands per physics step, newest at column j % width
        self.acc_hist = np.zeros((n, width))  # z'' at step boundaries
        self.width = width
        self.j = 0
        self.step_index = 0
        self.actions = np.zeros((n, n_pending))
        self.n_pending, self.vel_scale, self.delay_scale = n_pending, vel_scale, delay_scale
        self.peak_accel = np.zeros(n)
        self.peak_disp = np.zeros(n)
        self.left_cmd = np.zeros(n)
        self.rows = np.arange(n)
        self.w_accel, self.w_disp, self.w_force = 1.0, 1.0, 1.0 / 0.6

    def ground(self, frac: float) -> np.ndarray:
        s = (self.j + frac) * self.samples_per_step
        i = s.astype(np.int64)
        w = s - i
        i = np.minimum(i, self.rec.shape[1] - 2)
        a0 = self.rec[self.rows, i]
        a1 = self.rec[self.rows, i + 1]
        return a0 + w * (a1 - a0)

    def rates(self, x, v, y, f, ag, cmd, gain):
        u_abs_v = np.abs(v)
        mu = self.fmax - self.df * np.exp(-self.rate * u_abs_v)
        friction = mu * self.normal * y
        rest = -self.c * v - self.k * x - friction - self.incline
        free = np.where(gain == 0.0, cmd, (self.mass * cmd - gain * rest) / (self.mass + gain))
        u_direct = np.clip(free, -self.limit, self.limit)
        demand = cmd - gain * (rest + f) * self.inv_mass
        u = np.where(self.has_lag, f, u_direct)
        lag_in = np.clip(demand, -self.limit, self.limit)
        accel = (rest + u) * self.inv_mass
        dx = v
        dv = accel - ag
        dy = self.inv_y * (v - self.gamma * u_abs_v * y * np.abs(y) - self.beta * v * y * y)
        df = self.inv_lag * (lag_in - u)
        de = np.stack([-self.mass * ag * v, friction * v, self.c * v * v, u * v])
        return (dx, dv, dy, df, de), accel, u

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance one control period; returns (observations (N, 6 + n_pending) float32, rewards (N,))."""
        a = np.clip(np.asarray(actions, dtype=float).reshape(self.n), -1.0, 1.0)
        self.actions = np.concatenate([a[:, None], self.actions[:, :-1]], axis=1)
        ext = a * self.limit
        nd = self.n_delay
        inst_gain = np.where(nd == 0, self.gain, 0.0)
        delayed = (self.gain > 0) & (nd > 0)
        one_step = bool(((self.gain > 0) & (nd == 1)).any())  # only then is z''(t_j) needed up front
        cost = np.zeros(self.n)
        h = self.dt
        for _ in range(self.n_sub):
            j = self.j
            col = j % self.width
            self.ext_hist[:, col] = ext
            ext_d = self.ext_hist[self.rows, (j - nd) % self.width]
            ag0, agm, ag1 = self.ground(0.0), self.ground(0.5), self.ground(1.0)
            # z'' at boundaries j - nd and j - nd + 1 (for nd == 1 the latter is z''(t_j), computed now).
            acc0 = self.acc_hist[self.rows, (j - nd) % self.width]
            acc1 = self.acc_hist[self.rows, (j - nd + 1) % self.width]
            if one_step:
                _, now, _ = self.rates(self.x, self.v, self.y, self.f, ag0, ext_d - self.gain * acc0, np.zeros(self.n))
                acc1 = np.where(nd == 1, now, acc1)
            cmd0 = np.where(delayed, ext_d - self.gain * acc0, ext_d)
            cmdm = np.where(delayed, ext_d - self.gain * 0.5 * (acc0 + acc1), ext_d)
            cmd1 = np.where(delayed, ext_d - self.gain * acc1, ext_d)
            s0 = (self.x, self.v, self.y, self.f, self.energy)
            k1, acc_j, u_j = self.rates(*s0[:4], ag0, cmd0, inst_gain)
            adv = lambda s, k, w: tuple(si + w * ki for si, ki in zip(s, k))  # noqa: E731
            s1 = adv(s0, k1, 0.5 * h)
            k2, _, _ = self.rates(*s1[:4], agm, cmdm, inst_gain)
            s2 = adv(s0, k2, 0.5 * h)
            k3, _, _ = self.rates(*s2[:4], agm, cmdm, inst_gain)
            s3 = adv(s0, k3, h)
            k4, _, _ = self.rates(*s3[:4], ag1, cmd1, inst_gain)
            xj = self.x
            self.x, self.v, self.y, self.f, self.energy = (
                si + h / 6.0 * (a1 + 2 * (a2 + a3) + a4) for si, a1, a2, a3, a4 in zip(s0, k1, k2, k3, k4))
            self.acc_hist[:, col] = acc_j
            self.peak_accel = np.maximum(self.peak_accel, np.abs(acc_j))
            self.peak_disp = np.maximum(self.peak_disp, np.abs(xj))
            cost += self.w_accel * (acc_j / G) ** 2 + self.w_disp * (xj / self.stroke) ** 2 + self.w_force * (u_j / self.weight) ** 2
            self.left_cmd = cmd1
            self.j += 1
        self.step_index += 1
        return self.observe(), -cost / self.n_sub

    def observe(self) -> np.ndarray:
        ag = self.ground(0.0)
        inst_gain = np.where(self.n_delay == 0, self.gain, 0.0)
        _, accel, u = self.rates(self.x, self.v, self.y, self.f, ag, self.left_cmd, inst_gain)
        obs = np.empty((self.n, 6 + self.n_pending), dtype=np.float32)
        obs[:, 0] = accel / G
        obs[:, 1] = self.x / self.stroke
        obs[:, 2] = self.v / self.vel_scale
        obs[:, 3] = ag / G
        obs[:, 4] = np.where(self.limit > 0, u / np.where(self.limit > 0, self.limit, 1.0), 0.0)
        obs[:, 5] = self.delay_s / self.delay_scale
        obs[:, 6:] = self.actions
        return obs
