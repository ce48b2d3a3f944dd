"""A pure-NumPy, vectorized implementation of the same model: the reference for the Rust core.

It integrates the same equations (see ``docs/MODEL.md``) with the same RK4 step for N environments at
once, each with its own record, friction and actuator. The actuator chain is the Rust core's::

    command (+ virtual spring -k x) --[transport delay]--> demand --[limit]-->
      servo loop  sf'' + 2 zeta w sf' + w^2 sf = w^2 demand   (servo_freq_hz > 0)
      --[limit]--> lag  T f' = sf - f                          (actuator_lag_s > 0)  --> force u

with the in-loop acceleration feedback (delayed like the command; at delay 0 with the algebraic loop
solved when the force is the command itself), the virtual recentering spring through the actuator
(``spring_through_actuator = 1``) and the accelerometers' second-order Butterworth low pass
(``accel_filter_hz > 0``) on the deck's and the table's absolute accelerations. The servo loop, the
lag and the filters (and the load cells' low pass of the recorded force, ``load_cell_filter_hz > 0``)
are states integrated by the same RK4 stages as the deck. The servo valve's overlap is not here.

It exists for two reasons: the tests cross-check the Rust physics against it, and the benchmark
measures what a user would get without Rust. It is written for clarity and reasonable NumPy speed
(whole-array operations, no Python loop over environments), not to mirror the Rust code line by
line. It has no sensor noise and no episode termination.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from .motions import Motion
from .params import G, make_params

# Rows of the state array (one column per environment).
X, V, Y, F, SF, SR, AF, AR, GF, GR, E_IN, E_FRIC, E_DAMP, E_CTRL = range(14)
N_STATE = 14
# The load cells' filter of the recorded force, two rows more where some environment has it.
LF, LR = 14, 15

BUTTERWORTH_DAMPING = np.sqrt(0.5)
# Clip of the measured observation entries (accel g, disp/stroke, vel/scale, table g, force/limit, delay/scale).
OBS_HIGH = np.array([10.0, 2.0, 10.0, 10.0, 1.0, 100.0], dtype=np.float32)


def second_order(freq_hz: np.ndarray, zeta: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients (w^2, 2 zeta w) of second-order stages of natural frequency ``freq_hz`` (0: off)."""
    w = 2 * np.pi * freq_hz
    on = freq_hz > 0
    return np.where(on, w * w, 0.0), np.where(on, 2 * zeta * w, 0.0)


def equivalent_delay_s(p: Mapping[str, float]) -> float:
    """Equivalent delay of the actuator chain, s: minus the least-squares slope (with an intercept) of
    the command-to-force phase against angular frequency over 0.5-5 Hz, with the control period's
    zero-order hold, the (rounded) transport delay, the servo loop, the lag and the load cells' filter."""
    w = 2 * np.pi * np.linspace(0.5, 5.0, 451)
    r = p["delay_s"] / p["physics_dt_s"]
    # RK4 rounds the delay to the step; the exact map simulates it exactly (from one step on).
    delay = p["delay_s"] if p["wen_map"] == 1.0 and r >= 1.0 else np.rint(r) * p["physics_dt_s"]
    phase = -w * (delay + 0.5 * p["control_dt_s"])
    if p["servo_freq_hz"] > 0:
        wn = 2 * np.pi * p["servo_freq_hz"]
        phase -= np.arctan2(2 * p["servo_damping_ratio"] * wn * w, wn * wn - w * w)
    if p["actuator_lag_s"] > 0:
        phase -= np.arctan(w * p["actuator_lag_s"])
    if p["load_cell_filter_hz"] > 0:
        wc = 2 * np.pi * p["load_cell_filter_hz"]
        phase -= np.arctan2(2 * BUTTERWORTH_DAMPING * wc * w, wc * wc - w * w)
    return -float(np.polyfit(w, phase, 1)[0])


class NumpyBridgeBatch:
    """N bridges stepped together, one control period per :meth:`step`.

    ``params`` is one parameter dict per environment (physics and control steps must be shared),
    with the RK4 scheme (``wen_map = 0``; :data:`isobridge.params.RK4` gives it at 0.1 ms);
    ``gain_kg`` the in-loop acceleration-feedback gain per environment (0 = none).
    """

    def __init__(self, params: Sequence[Mapping[str, float]], motions: Sequence[Motion], gain_kg: Sequence[float] | float = 0.0,
                 n_pending: int = 5, vel_scale: float = 0.5, delay_scale: float = 0.1):
        ps = [make_params(p) for p in params]
        for i, p in enumerate(ps):
            if p["wen_map"] != 0.0:
                raise ValueError(f"parameter set {i}: the NumPy reference integrates eq. (3) by RK4 only; give wen_map = 0 "
                                 "(isobridge.params.RK4: wen_map 0, physics_dt_s 1e-4)")
            if p["valve_overlap_n"] != 0.0:
                raise ValueError(f"parameter set {i}: the NumPy reference has no servo-valve overlap; give valve_overlap_n = 0 "
                                 "(the Rust core's tests check the valve against the linear loops it reduces to)")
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
        # The recentering spring acts on the deck, or (virtual) through the actuator's command.
        k = mass * omega**2
        virtual = col("spring_through_actuator") == 1.0
        self.k = np.where(virtual, 0.0, k)
        self.k_virtual = np.where(virtual, k, 0.0)
        self.c = 2 * col("damping_ratio") * omega * mass
        self.normal = col("weight_n") * np.cos(theta)
        self.incline = col("weight_n") * np.sin(theta)
        self.fmax, self.df, self.rate = col("fmax"), col("df"), col("friction_rate_s_per_m")
        self.inv_y, self.gamma, self.beta = 1.0 / col("wen_y_m"), col("wen_gamma"), col("wen_beta")
        self.limit = col("force_limit_n")
        # Actuator: optional servo loop, optional lag; without either the force is the command.
        lag = col("actuator_lag_s")
        self.has_lag = lag > 0
        self.inv_lag = np.where(self.has_lag, 1.0 / np.where(self.has_lag, lag, 1.0), 0.0)
        self.has_servo = col("servo_freq_hz") > 0
        self.servo_w2, self.servo_2zw = second_order(col("servo_freq_hz"), col("servo_damping_ratio"))
        self.direct = ~(self.has_servo | self.has_lag)
        # Accelerometers: optional Butterworth low pass of the deck's and the table's accelerations.
        self.filtered = col("accel_filter_hz") > 0
        self.filter_w2, self.filter_2zw = second_order(col("accel_filter_hz"), BUTTERWORTH_DAMPING)
        # Load cells: optional Butterworth low pass of the recorded force (outside the loop).
        self.load_cell_filtered = col("load_cell_filter_hz") > 0
        self.load_cells = bool(self.load_cell_filtered.any())
        self.load_cell_w2, self.load_cell_2zw = second_order(col("load_cell_filter_hz"), BUTTERWORTH_DAMPING)
        self.weight, self.stroke = col("weight_n"), col("stroke_limit_m")
        self.gain = np.broadcast_to(np.asarray(gain_kg, dtype=float), (n,)).copy()
        self.n_delay = np.rint(col("delay_s") / self.dt).astype(np.int64)
        self.equivalent_delay = np.array([equivalent_delay_s(p) for p in ps])
        # The undelayed (delay 0) law, evaluated at every RK stage: a gain on the true z'' (unfiltered;
        # an algebraic loop when the force is direct), a gain on the filtered measurement (a state), and
        # the virtual spring on the stage's x.
        undelayed = self.n_delay == 0
        self.law_now = self._law(np.where(undelayed, self.gain, 0.0), np.where(undelayed, self.k_virtual, 0.0))
        self.law_none = self._law(np.zeros(n), np.zeros(n))
        # Records padded with zeros: past the end the table is at rest, as in the Rust core.
        npts = np.array([m.accel.size for m in motions])
        self.rec = np.zeros((n, npts.max() + 2))
        for i, m in enumerate(motions):
            self.rec[i, : m.accel.size] = m.accel
        self.samples_per_step = self.dt / np.array([m.dt for m in motions])
        total = np.array([m.duration for m in motions]) + col("tail_s")
        self.n_steps = np.maximum(np.ceil(total / ps[0]["control_dt_s"] - 1e-9), 1).astype(np.int64)
        # State (rows X..E_CTRL) and the histories at physics-step boundaries, newest at column j % width.
        self.s = np.zeros((N_STATE + 2 * self.load_cells, n))
        width = int(self.n_delay.max()) + 2
        self.ext_hist = np.zeros((n, width))  # external commands per physics step
        self.acc_hist = np.zeros((n, width))  # measured z'' at step boundaries (the filter state, or z'')
        self.x_hist = np.zeros((n, width))  # x at step boundaries (for the delayed virtual spring)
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

    def _law(self, gain: np.ndarray, spring: np.ndarray) -> dict[str, np.ndarray]:
        """An undelayed in-loop law: the gain goes on the true z'' unfiltered, on the filter state filtered."""
        true_gain = np.where(self.filtered, 0.0, gain)
        return dict(gain=true_gain, measured_gain=np.where(self.filtered, gain, 0.0), spring=spring,
                    inv_mass_plus_gain=1.0 / (self.mass + true_gain))

    def ground(self, frac: float) -> np.ndarray:
        s = (self.j + frac) * self.samples_per_step
        i = s.astype(np.int64)
        w = s - i
        i = np.minimum(i, self.rec.shape[1] - 2)
        a0 = self.rec[self.rows, i]
        a1 = self.rec[self.rows, i + 1]
        return a0 + w * (a1 - a0)

    def rates(self, s: np.ndarray, ag: np.ndarray, cmd: np.ndarray, law: Mapping[str, np.ndarray]):
        """State derivative (N_STATE, n) at ``s`` under table acceleration ``ag``, the (delayed) command
        ``cmd`` and the undelayed ``law``; also the true z'', the measured z'' and the force u."""
        x, v, y, f, sf, sr, af, ar, gf, gr = s[:E_IN]
        lim = self.limit
        abs_v = np.abs(v)
        mu = self.fmax - self.df * np.exp(-self.rate * abs_v)
        friction = mu * self.normal * y
        rest = -self.c * v - self.k * x - friction - self.incline  # every force on the deck but the actuator's
        cmd = cmd - law["spring"] * x - law["measured_gain"] * af
        gain = law["gain"]
        # Direct force: u = clamp(cmd - gain z''), z'' = (rest + u)/m, the unique root.
        free = np.where(gain == 0.0, cmd, (self.mass * cmd - gain * rest) * law["inv_mass_plus_gain"])
        u_direct = np.clip(free, -lim, lim)
        # Force as a state (servo and/or lag): the command, with the feedback on z'', only drives it.
        u_state = np.where(self.has_lag, f, np.clip(sf, -lim, lim))
        demand_state = np.clip(cmd - gain * (rest + u_state) * self.inv_mass, -lim, lim)
        u = np.where(self.direct, u_direct, u_state)
        demand = np.where(self.direct, u_direct, demand_state)
        accel = (rest + u) * self.inv_mass
        r = np.empty_like(s)
        r[X] = v
        r[V] = accel - ag
        r[Y] = self.inv_y * (v - self.gamma * abs_v * y * np.abs(y) - self.beta * v * y * y)
        r[SF] = sr
        r[SR] = self.servo_w2 * (demand - sf) - self.servo_2zw * sr
        r[F] = self.inv_lag * (np.where(self.has_servo, np.clip(sf, -lim, lim), demand) - f)
        r[AF] = ar
        r[AR] = self.filter_w2 * (accel - af) - self.filter_2zw * ar
        r[GF] = gr
        r[GR] = self.filter_w2 * (ag - gf) - self.filter_2zw * gr
        r[E_IN] = -self.mass * ag * v
        r[E_FRIC] = friction * v
        r[E_DAMP] = self.c * v * v
        r[E_CTRL] = u * v
        if self.load_cells:
            r[LF] = s[LR]
            r[LR] = self.load_cell_w2 * (u - s[LF]) - self.load_cell_2zw * s[LR]
        measured = np.where(self.filtered, af, accel)
        return r, accel, measured, u

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance one control period; returns (observations (N, 6 + n_pending) float32, rewards (N,))."""
        a = np.clip(np.asarray(actions, dtype=float).reshape(self.n), -1.0, 1.0)
        self.actions = np.concatenate([a[:, None], self.actions[:, :-1]], axis=1)
        ext = a * self.limit
        nd = self.n_delay
        delayed_gain = (self.gain > 0) & (nd > 0)
        delayed_spring = (self.k_virtual > 0) & (nd > 0)
        # With one step of delay the unfiltered law needs z''(t_j) before the step: computed up front.
        now_needed = delayed_gain & (nd == 1) & ~self.filtered
        any_now = bool(now_needed.any())
        cost = np.zeros(self.n)
        h = self.dt
        for _ in range(self.n_sub):
            j = self.j
            col = j % self.width
            old, new = (j - nd) % self.width, (j - nd + 1) % self.width  # boundaries j - n and j - n + 1
            s0 = self.s
            self.ext_hist[:, col] = ext
            self.x_hist[:, col] = s0[X]
            # The filtered measurement is a state, known at the start of the step; z'' is stored after it.
            self.acc_hist[self.filtered, col] = s0[AF, self.filtered]
            ext_d = self.ext_hist[self.rows, old]
            ag0, agm, ag1 = self.ground(0.0), self.ground(0.5), self.ground(1.0)
            # The delayed law -gain a_m(t - tau) - k x(t - tau), lerp'd between the two boundaries.
            acc0, acc1 = self.acc_hist[self.rows, old], self.acc_hist[self.rows, new]
            x0, x1 = self.x_hist[self.rows, old], self.x_hist[self.rows, new]
            spring0 = np.where(delayed_spring, self.k_virtual * x0, 0.0)
            springm = np.where(delayed_spring, self.k_virtual * 0.5 * (x0 + x1), 0.0)
            spring1 = np.where(delayed_spring, self.k_virtual * x1, 0.0)
            cmd0 = np.where(delayed_gain, ext_d - self.gain * acc0, ext_d) - spring0
            if any_now:
                _, now, _, _ = self.rates(s0, ag0, cmd0, self.law_none)
                acc1 = np.where(now_needed, now, acc1)
            cmdm = np.where(delayed_gain, ext_d - self.gain * 0.5 * (acc0 + acc1), ext_d) - springm
            cmd1 = np.where(delayed_gain, ext_d - self.gain * acc1, ext_d) - spring1
            law = self.law_now
            k1, acc_j, _, u_j = self.rates(s0, ag0, cmd0, law)
            k2 = self.rates(s0 + 0.5 * h * k1, agm, cmdm, law)[0]
            k3 = self.rates(s0 + 0.5 * h * k2, agm, cmdm, law)[0]
            k4 = self.rates(s0 + h * k3, ag1, cmd1, law)[0]
            self.s = s0 + h / 6.0 * (k1 + 2 * (k2 + k3) + k4)
            self.acc_hist[~self.filtered, col] = acc_j[~self.filtered]
            xj = s0[X]
            self.peak_accel = np.maximum(self.peak_accel, np.abs(acc_j))
            self.peak_disp = np.maximum(self.peak_disp, np.abs(xj))
            # The control effort: the actuator's force beyond the ideal recentering spring.
            effort = (u_j + self.k_virtual * xj) / self.weight
            cost += self.w_accel * (acc_j / G) ** 2 + self.w_disp * (xj / self.stroke) ** 2 + self.w_force * effort**2
            self.left_cmd = cmd1
            self.j += 1
        self.step_index += 1
        return self.observe(), -cost / self.n_sub

    def observe(self) -> np.ndarray:
        """The observation now (the left limit): measured accelerations (filtered when the filter is on)."""
        ag = self.ground(0.0)
        _, _, measured, u = self.rates(self.s, ag, self.left_cmd, self.law_now)
        obs = np.empty((self.n, 6 + self.n_pending), dtype=np.float32)
        obs[:, 0] = measured / G
        obs[:, 1] = self.s[X] / self.stroke
        obs[:, 2] = self.s[V] / self.vel_scale
        obs[:, 3] = np.where(self.filtered, self.s[GF], ag) / G
        if self.load_cells:
            u = np.where(self.load_cell_filtered, self.s[LF], u)
        obs[:, 4] = np.where(self.limit > 0, u / np.where(self.limit > 0, self.limit, 1.0), 0.0)
        obs[:, 5] = self.equivalent_delay / self.delay_scale
        obs[:, :6] = np.clip(obs[:, :6], -OBS_HIGH, OBS_HIGH)
        obs[:, 6:] = self.actions
        return obs
