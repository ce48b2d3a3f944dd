"""The user's alternative: the bridge as a researcher would write it in plain NumPy.

The same equations as isobridge (docs/MODEL.md), vectorized over N bridges, integrated with
semi-implicit (symplectic) Euler at a fixed step (0.1 ms by default): the deck with friction
``mu(v) N y`` and the Wen variable by its differential equation, the recentering spring virtual
(through the actuator) or physical, the actuator as a transport delay (a ring buffer) into a
second-order servo loop with the force limit, and optionally the paper's law ``u = -g z''``, delayed
like the command (or, at zero delay with the ideal actuator, solved exactly as ``z'' = rest / (m +
g)``). About 65 NumPy calls per step in the plain form, metrics included (counted for the
default loop; the careful form about 55); no Rust, no RK4.

It is what the benchmark compares isobridge with (experiments/benchmarks/bench_accuracy.py): its
speed at N = 1024, and its accuracy against the converged reference. ``PlainNumpyBridges`` is
deliberately plain: one loop over time, whole-array operations inside, as most would first write it.
``CarefulNumpyBridges`` is the same equations and the same scheme written as a careful NumPy user
would: the record read incrementally, in-place ufuncs into preallocated arrays, constants folded.
Its results agree with the plain script's to rounding (tested), and it ran 1.7x as fast, so
the benchmark holds isobridge against the faster of the two.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

G = 9.80665


class PlainNumpyBridges:
    """N bridges under ``motions`` (objects with ``accel`` in m/s^2 and ``dt`` in s), one parameter
    dict for all (isobridge's names and defaults: ``isobridge.make_params()``), in-loop gain
    ``gain_kg`` (0: passive)."""

    def __init__(self, motions: Sequence, params: Mapping[str, float], gain_kg: float = 0.0, dt: float = 1e-4):
        p = params
        n = len(motions)
        self.n, self.dt = n, dt
        self.m = p["weight_n"] / G
        w = 2 * np.pi / p["period_s"]
        k = self.m * w * w
        self.virtual = p["spring_through_actuator"] == 1.0
        self.k_deck = 0.0 if self.virtual else k
        self.k_cmd = k if self.virtual else 0.0
        self.c = 2 * p["damping_ratio"] * w * self.m
        th = np.radians(p["incline_deg"])
        self.N, self.Wsin = p["weight_n"] * np.cos(th), p["weight_n"] * np.sin(th)
        self.fmax, self.df, self.a = p["fmax"], p["df"], p["friction_rate_s_per_m"]
        self.inv_Y, self.beta, self.gamma = 1 / p["wen_y_m"], p["wen_beta"], p["wen_gamma"]
        self.lim = p["force_limit_n"]
        self.servo = p["servo_freq_hz"] > 0
        ws = 2 * np.pi * p["servo_freq_hz"]
        self.w2, self.zw2 = ws * ws, 2 * p["servo_damping_ratio"] * ws
        self.g = gain_kg
        self.nd = int(round(p["delay_s"] / dt))
        # Records padded with zeros (the table is at rest after its record), sampled by linear
        # interpolation at each step.
        L = max(m.accel.size for m in motions) + 2
        self.rec = np.zeros((n, L))
        for i, mo in enumerate(motions):
            self.rec[i, : mo.accel.size] = mo.accel
        self.rdt = np.array([mo.dt for mo in motions])
        self.dur = np.array([mo.accel.size * mo.dt for mo in motions])
        self.rows = np.arange(n)
        self.x, self.v, self.y = np.zeros(n), np.zeros(n), np.zeros(n)
        self.sf, self.sr = np.zeros(n), np.zeros(n)
        self.buf = np.zeros((self.nd + 1, n))  # ring buffer of actuator commands
        self.acc = np.zeros(n)  # z'' at the previous step (for the delayed law)
        self.t, self.j = 0.0, 0
        self.peak_a, self.peak_x, self.sum_a2, self.n_a2 = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)

    def advance(self, steps: int) -> None:
        """Take ``steps`` Euler steps."""
        dt, n = self.dt, self.n
        for _ in range(steps):
            s = self.t / self.rdt
            i = s.astype(np.int64)
            f = s - i
            i = np.minimum(i, self.rec.shape[1] - 2)
            ag = self.rec[self.rows, i] * (1 - f) + self.rec[self.rows, i + 1] * f
            mu = self.fmax - self.df * np.exp(-self.a * np.abs(self.v))
            rest = -self.c * self.v - self.k_deck * self.x - mu * self.N * self.y - self.Wsin
            # The command now: the virtual spring and the law on what the sensors read now; it acts
            # after the delay (the ring buffer).
            cmd = -self.k_cmd * self.x - self.g * self.acc
            if self.nd == 0 and not self.servo:
                # Zero delay, ideal actuator: u = -g z'' with z'' = (rest + u) / m, solved.
                u = np.clip(-self.k_cmd * self.x - self.g * rest / (self.m + self.g), -self.lim, self.lim)
            else:
                self.buf[self.j % (self.nd + 1)] = cmd
                demand = np.clip(self.buf[(self.j + 1) % (self.nd + 1)] if self.nd else cmd, -self.lim, self.lim)
                if self.servo:
                    self.sr += dt * (self.w2 * (demand - self.sf) - self.zw2 * self.sr)
                    self.sf += dt * self.sr
                    u = np.clip(self.sf, -self.lim, self.lim)
                else:
                    u = demand
            z2 = (rest + u) / self.m
            self.v += dt * (z2 - ag)
            self.x += dt * self.v
            self.y += dt * self.inv_Y * (self.v - self.gamma * np.abs(self.v) * self.y * np.abs(self.y) - self.beta * self.v * self.y * self.y)
            self.acc = z2
            np.maximum(self.peak_a, np.abs(z2), out=self.peak_a)
            np.maximum(self.peak_x, np.abs(self.x), out=self.peak_x)
            in_rec = self.t < self.dur
            self.sum_a2 += z2 * z2 * in_rec
            self.n_a2 += in_rec
            self.t += dt
            self.j += 1

    def metrics(self) -> dict[str, np.ndarray]:
        return {"peak_abs_accel": self.peak_a, "rms_abs_accel": np.sqrt(self.sum_a2 / np.maximum(self.n_a2, 1)), "peak_rel_disp": self.peak_x}


class CarefulNumpyBridges(PlainNumpyBridges):
    """The same equations and scheme as :class:`PlainNumpyBridges`, written for speed in plain
    NumPy: each row's table acceleration on its current record segment as ``slope t + c``, renewed
    only for the rows whose segment ended (the plain script's interpolation, two gathers per step,
    was a third of its step); every operation in place into preallocated arrays; the limits by
    ``np.minimum``/``np.maximum`` (``np.clip`` costs several times as much)."""

    def __init__(self, motions: Sequence, params: Mapping[str, float], gain_kg: float = 0.0, dt: float = 1e-4):
        super().__init__(motions, params, gain_kg, dt)
        n = self.n
        self.slope, self.c0, self.next_t = np.zeros(n), np.zeros(n), np.zeros(n)
        self._segments(np.arange(n))
        self.ag, self.mask = np.empty(n), np.empty(n, bool)
        self.t1, self.t2, self.t3, self.t4 = (np.empty(n) for _ in range(4))

    def _segments(self, r: np.ndarray) -> None:
        """Rows ``r``'s record segments at the current time: ``ag = slope t + c0`` until ``next_t``."""
        last = self.rec.shape[1] - 2
        rdt = self.rdt[r]
        i = np.minimum((self.t / rdt).astype(np.int64), last)
        a0, a1 = self.rec[r, i], self.rec[r, i + 1]
        slope = (a1 - a0) / rdt
        self.slope[r] = slope
        self.c0[r] = a0 - slope * (i * rdt)
        self.next_t[r] = np.where(i < last, (i + 1) * rdt, np.inf)

    def advance(self, steps: int) -> None:
        """Take ``steps`` Euler steps (the plain script's, operation for operation in value)."""
        dt, m, g, lim, nd = self.dt, self.m, self.g, self.lim, self.nd
        fmax, neg_a, n_df, c, kd, kc, N, Ws = self.fmax, -self.a, -self.df, self.c, self.k_deck, self.k_cmd, self.N, self.Wsin
        dY, gam, bet, w2dt, zw2dt = dt * self.inv_Y, self.gamma, self.beta, self.w2 * dt, self.zw2 * dt
        x, v, y, sf, sr, ag, mask = self.x, self.v, self.y, self.sf, self.sr, self.ag, self.mask
        t1, t2, t3, t4 = self.t1, self.t2, self.t3, self.t4
        lo, hi = np.maximum, np.minimum
        ideal = nd == 0 and not self.servo
        for _ in range(steps):
            t = self.t
            np.greater_equal(t, self.next_t, out=mask)
            if mask.any():
                self._segments(np.flatnonzero(mask))
            np.multiply(self.slope, t, out=ag)
            ag += self.c0
            # rest = -c v - k x - mu N y - W sin(theta), mu = fmax - df exp(-a |v|)   (into t1)
            np.abs(v, out=t3)
            np.multiply(t3, neg_a, out=t4)
            np.exp(t4, out=t4)
            t4 *= n_df
            t4 += fmax
            np.multiply(t4, N, out=t1)
            t1 *= y
            np.multiply(v, c, out=t2)
            t1 += t2
            if kd:
                np.multiply(x, kd, out=t2)
                t1 += t2
            t1 += Ws
            np.negative(t1, out=t1)
            if ideal:
                # u = -kc x - g rest / (m + g), limited: the algebraic loop solved, as the plain script
                u = np.multiply(t1, -g / (m + g), out=t2)
                if kc:
                    np.multiply(x, kc, out=t4)
                    u -= t4
                hi(u, lim, out=u)
                lo(u, -lim, out=u)
            else:
                cmd = self.buf[self.j % (nd + 1)]
                np.multiply(x, -kc, out=cmd)
                if g:
                    np.multiply(self.acc, g, out=t2)
                    cmd -= t2
                u = hi(self.buf[(self.j + 1) % (nd + 1)] if nd else cmd, lim, out=t2)
                lo(u, -lim, out=u)
                if self.servo:
                    u -= sf
                    u *= w2dt
                    np.multiply(sr, zw2dt, out=t4)
                    u -= t4
                    sr += u
                    np.multiply(sr, dt, out=t4)
                    sf += t4
                    hi(sf, lim, out=u)
                    lo(u, -lim, out=u)
            z2 = np.add(t1, u, out=self.acc if g else t1)
            z2 /= m
            np.abs(z2, out=t3)
            lo(self.peak_a, t3, out=self.peak_a)
            np.greater(self.dur, t, out=mask)
            np.multiply(z2, z2, out=t3)
            t3 *= mask
            self.sum_a2 += t3
            self.n_a2 += mask
            np.subtract(z2, ag, out=t3)
            t3 *= dt
            v += t3
            np.multiply(v, dt, out=t3)
            x += t3
            np.abs(x, out=t3)
            lo(self.peak_x, t3, out=self.peak_x)
            # y += dt / Y (v - gamma |v| y |y| - beta v y^2)
            np.abs(y, out=t1)
            t1 *= y
            np.abs(v, out=t3)
            t1 *= t3
            t1 *= gam
            np.multiply(y, y, out=t2)
            t2 *= v
            t2 *= bet
            t1 += t2
            np.subtract(v, t1, out=t1)
            t1 *= dY
            y += t1
            self.t += dt
            self.j += 1


def simulate(motions: Sequence, params: Mapping[str, float], gain_kg: float = 0.0, dt: float = 1e-4, tail_s: float | None = None, careful: bool = False) -> dict[str, np.ndarray]:
    """Run every motion to its end plus the tail (``params['tail_s']`` by default); the metrics
    (``careful``: with :class:`CarefulNumpyBridges`)."""
    b = (CarefulNumpyBridges if careful else PlainNumpyBridges)(motions, params, gain_kg, dt)
    total = float(b.dur.max()) + (params["tail_s"] if tail_s is None else tail_s)
    b.advance(int(np.ceil(total / dt - 1e-9)))
    return b.metrics()
