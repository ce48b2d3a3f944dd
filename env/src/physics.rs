//! The equations of motion and the one substep function everything else calls.
//!
//! Relative coordinates: `x = z - x0` (deck relative to table), `v = x'`. With `z'' = x'' + x0''`,
//! equation (1) of the paper becomes
//!
//! ```text
//! m z'' = -c v - k x - mu(v) N y - W sin(theta) + u,      N = W cos(theta)
//! mu(v) = fmax - df exp(-a |v|)                            (15)
//! Y y'  = v - gamma |v| y |y| - beta v y^2                 (3)
//! x''   = z'' - x0''
//! T f'  = clamp(command) - f                               (optional actuator lag)
//! ```
//!
//! The state also carries the work integrals (input, friction, damping, control), integrated by the same
//! RK4 stages as the motion, so the energy balance checks the integrator itself.

use crate::params::BridgeParams;

/// Constants derived from [`BridgeParams`] for the hot loop. Plain `Copy` data.
#[derive(Clone, Copy, Debug)]
pub struct Model {
    /// Deck mass, kg.
    pub mass: f64,
    /// 1 / mass, 1/kg.
    pub inv_mass: f64,
    /// Recentering spring stiffness, N/m.
    pub stiffness: f64,
    /// Viscous damping coefficient, N s/m.
    pub damping: f64,
    /// Normal force on the bearings, `W cos(theta)`, N.
    pub normal_force: f64,
    /// Gravity component along the inclined bearings, `W sin(theta)`, N.
    pub incline_force: f64,
    pub fmax: f64,
    pub df: f64,
    /// Friction rate `a`, s/m.
    pub rate: f64,
    /// 1 / Y, 1/m.
    pub inv_wen_y: f64,
    pub gamma: f64,
    pub beta: f64,
    /// Actuator force limit, N.
    pub force_limit: f64,
    /// 1 / lag time constant, 1/s; 0 means no lag (force follows the command at once).
    pub inv_lag: f64,
}

impl Model {
    pub fn new(p: &BridgeParams) -> Model {
        let mass = p.mass_kg();
        let omega = 2.0 * std::f64::consts::PI / p.period_s;
        let theta = p.incline_deg.to_radians();
        Model {
            mass,
            inv_mass: 1.0 / mass,
            stiffness: mass * omega * omega,
            damping: 2.0 * p.damping_ratio * omega * mass,
            normal_force: p.weight_n * theta.cos(),
            incline_force: p.weight_n * theta.sin(),
            fmax: p.fmax,
            df: p.df,
            rate: p.friction_rate_s_per_m,
            inv_wen_y: 1.0 / p.wen_y_m,
            gamma: p.wen_gamma,
            beta: p.wen_beta,
            force_limit: p.force_limit_n,
            inv_lag: if p.actuator_lag_s > 0.0 { 1.0 / p.actuator_lag_s } else { 0.0 },
        }
    }

    /// Coefficient of friction at relative velocity `v` (m/s), equation (15).
    ///
    /// For `a|v| > 40`, `df exp(-a|v|) <= fmax e^-40 < fmax 2^-54`, less than half an ulp of `fmax`
    /// (as `df <= fmax`), so the rounded result is `fmax` exactly: the exponential is skipped, bit for bit.
    #[inline(always)]
    pub fn mu(&self, v: f64) -> f64 {
        let x = self.rate * v.abs();
        if x > 40.0 {
            self.fmax
        } else {
            self.fmax - self.df * (-x).exp()
        }
    }
}

/// Cumulative work terms, J.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Energy {
    /// Input energy `-int m x0'' v dt` (relative-energy formulation).
    pub input: f64,
    /// Work dissipated (and, for the Wen element, briefly stored) by friction, `int F_f v dt`.
    pub friction: f64,
    /// Viscous damping dissipation `int c v^2 dt`.
    pub damping: f64,
    /// Work done by the actuator on the deck `int u v dt` (negative when it extracts energy).
    pub control: f64,
}

/// Dynamic state. Small and `Copy`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct State {
    /// Relative displacement deck - table, m.
    pub rel_disp: f64,
    /// Relative velocity, m/s.
    pub rel_vel: f64,
    /// Wen hysteretic variable, dimensionless, |y| <= 1.
    pub wen_y: f64,
    /// Actuator force (state of the lag filter; unused without lag), N.
    pub actuator_force: f64,
    pub energy: Energy,
}

impl State {
    pub fn is_finite(&self) -> bool {
        self.rel_disp.is_finite()
            && self.rel_vel.is_finite()
            && self.wen_y.is_finite()
            && self.actuator_force.is_finite()
            && self.energy.input.is_finite()
            && self.energy.friction.is_finite()
            && self.energy.damping.is_finite()
            && self.energy.control.is_finite()
    }

    /// Kinetic + spring + gravity potential energy (relative frame), J.
    pub fn stored_energy(&self, m: &Model) -> f64 {
        0.5 * m.mass * self.rel_vel * self.rel_vel
            + 0.5 * m.stiffness * self.rel_disp * self.rel_disp
            + m.incline_force * self.rel_disp
    }
}

/// Signals at one instant: what sensors would read and what the metrics need.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Outputs {
    /// Absolute deck acceleration z'', m/s^2.
    pub abs_accel: f64,
    /// Force the actuator applies to the deck, N.
    pub control_force: f64,
    /// Friction force, N.
    pub friction_force: f64,
    /// True when the demanded force reached or exceeded the limit.
    pub saturated: bool,
}

/// What drives one substep: the table acceleration and the actuator command at the start, middle and
/// end of the step, and the gain of an instantaneous (undelayed) absolute-acceleration feedback.
#[derive(Clone, Copy, Debug, Default)]
pub struct Drive {
    /// Table (ground) acceleration x0'' at t, t + dt/2, t + dt, m/s^2.
    pub ground_accel: [f64; 3],
    /// Delayed actuator command at t, t + dt/2, t + dt, N (before the limit).
    pub command: [f64; 3],
    /// Gain `alpha` of `command += -alpha z''(t)` evaluated at the same instant, kg (0 = none). With
    /// no actuator lag this is an algebraic loop, solved exactly in every RK stage.
    pub instant_gain: f64,
}

#[derive(Clone, Copy, Debug, Default)]
struct Rates {
    x: f64,
    v: f64,
    y: f64,
    f: f64,
    e_in: f64,
    e_fric: f64,
    e_damp: f64,
    e_ctrl: f64,
}

/// A demand at or beyond the limit (a zero demand never saturates, even with a zero limit).
#[inline(always)]
fn saturates(demand: f64, lim: f64) -> bool {
    demand != 0.0 && demand.abs() >= lim
}

/// State derivative and instantaneous outputs at state `s` with table acceleration `ag`, command
/// `cmd` (N) and instantaneous acceleration-feedback gain `gain` (kg).
#[inline(always)]
fn rates(m: &Model, s: &State, ag: f64, cmd: f64, gain: f64) -> (Rates, Outputs) {
    let v = s.rel_vel;
    let y = s.wen_y;
    let friction = m.mu(v) * m.normal_force * y;
    // Every force on the deck but the actuator's.
    let rest = -m.damping * v - m.stiffness * s.rel_disp - friction - m.incline_force;
    let lim = m.force_limit;
    let (u, lag_input, saturated) = if m.inv_lag > 0.0 {
        // The force is a state; the command (with feedback on the current acceleration) only drives it.
        let u = s.actuator_force;
        let demand = cmd - gain * (rest + u) * m.inv_mass;
        (u, demand.clamp(-lim, lim), saturates(demand, lim))
    } else {
        // u = clamp(cmd - gain z''), z'' = (rest + u)/m: unique root (the map is monotone in u).
        let free = if gain == 0.0 { cmd } else { (m.mass * cmd - gain * rest) / (m.mass + gain) };
        let u = free.clamp(-lim, lim);
        (u, u, saturates(free, lim))
    };
    let abs_accel = (rest + u) * m.inv_mass;
    let r = Rates {
        x: v,
        v: abs_accel - ag,
        y: m.inv_wen_y * (v - m.gamma * v.abs() * y * y.abs() - m.beta * v * y * y),
        f: m.inv_lag * (lag_input - u),
        e_in: -m.mass * ag * v,
        e_fric: friction * v,
        e_damp: m.damping * v * v,
        e_ctrl: u * v,
    };
    (r, Outputs { abs_accel, control_force: u, friction_force: friction, saturated })
}

#[inline(always)]
fn advance(s: &State, r: &Rates, h: f64) -> State {
    State {
        rel_disp: s.rel_disp + h * r.x,
        rel_vel: s.rel_vel + h * r.v,
        wen_y: s.wen_y + h * r.y,
        actuator_force: s.actuator_force + h * r.f,
        energy: Energy {
            input: s.energy.input + h * r.e_in,
            friction: s.energy.friction + h * r.e_fric,
            damping: s.energy.damping + h * r.e_damp,
            control: s.energy.control + h * r.e_ctrl,
        },
    }
}

/// Outputs at state `s` under `ag`, `cmd`, `gain` without advancing (a sensor reading).
#[inline]
pub fn outputs(m: &Model, s: &State, ag: f64, cmd: f64, gain: f64) -> Outputs {
    rates(m, s, ag, cmd, gain).1
}

/// Advance `s` by one step `dt` with the classical fourth-order Runge-Kutta scheme.
///
/// Returns the outputs at the start of the step (the right limit at t), which is where samples are
/// taken. Allocation-free; this is the only place the equations of motion are integrated.
#[inline]
pub fn substep(m: &Model, s: &mut State, d: &Drive, dt: f64) -> Outputs {
    let (k1, out) = rates(m, s, d.ground_accel[0], d.command[0], d.instant_gain);
    let (k2, _) = rates(m, &advance(s, &k1, 0.5 * dt), d.ground_accel[1], d.command[1], d.instant_gain);
    let (k3, _) = rates(m, &advance(s, &k2, 0.5 * dt), d.ground_accel[1], d.command[1], d.instant_gain);
    let (k4, _) = rates(m, &advance(s, &k3, dt), d.ground_accel[2], d.command[2], d.instant_gain);
    let w = dt / 6.0;
    let sum = Rates {
        x: k1.x + 2.0 * (k2.x + k3.x) + k4.x,
        v: k1.v + 2.0 * (k2.v + k3.v) + k4.v,
        y: k1.y + 2.0 * (k2.y + k3.y) + k4.y,
        f: k1.f + 2.0 * (k2.f + k3.f) + k4.f,
        e_in: k1.e_in + 2.0 * (k2.e_in + k3.e_in) + k4.e_in,
        e_fric: k1.e_fric + 2.0 * (k2.e_fric + k3.e_fric) + k4.e_fric,
        e_damp: k1.e_damp + 2.0 * (k2.e_damp + k3.e_damp) + k4.e_damp,
        e_ctrl: k1.e_ctrl + 2.0 * (k2.e_ctrl + k3.e_ctrl) + k4.e_ctrl,
    };
    *s = advance(s, &sum, w);
    out
}
