"""The user's alternative: the bridge as a researcher would write it in plain NumPy.

The same equations as isobridge (docs/MODEL.md), vectorized over N bridges, integrated with
semi-implicit (symplectic) Euler at a fixed step (0.1 ms by default): the deck with friction
``mu(v) N y`` and the Wen variable by its differential equation, the recentering spring virtual
(through the actuator) or physical, the actuator as a transport delay (a ring buffer) into a
second-order servo loop with the force limit, and optionally the paper's law ``u = -g z''``, delayed
like the command (or, at zero delay with the ideal actuator, solved exactly as ``z'' = rest / (m +
g)``). About twenty array operations per step, metrics included; no Rust, no RK4.

It is what the benchmark compares isobridge with (experiments/benchmarks/bench_accuracy.py): its
speed at N = 1024, and its accuracy against the converged reference. It is deliberately plain: one
loop over time, whole-array operations inside.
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


def simulate(motions: Sequence, params: Mapping[str, float], gain_kg: float = 0.0, dt: float = 1e-4, tail_s: float | None = None) -> dict[str, np.ndarray]:
    """Run every motion to its end plus the tail (``params['tail_s']`` by default); the metrics."""
    b = PlainNumpyBridges(motions, params, gain_kg, dt)
    total = float(b.dur.max()) + (params["tail_s"] if tail_s is None else tail_s)
    b.advance(int(np.ceil(total / dt - 1e-9)))
    return b.metrics()
