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

use crate::lanes::{Lanes, Mask};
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

// ---- The equations, on L environments at once ----------------------------------------------------
// Everything below is written once, over `Lanes<L>`: the single env runs it with L = 1, the batch
// engine with L = 4, and every lane computes exactly what one lane would (see `lanes`).

/// [`Model`] for L environments.
#[derive(Clone, Copy, Debug)]
pub struct ModelLanes<const L: usize> {
    pub mass: Lanes<L>,
    pub inv_mass: Lanes<L>,
    pub stiffness: Lanes<L>,
    pub damping: Lanes<L>,
    pub normal_force: Lanes<L>,
    pub incline_force: Lanes<L>,
    pub fmax: Lanes<L>,
    pub df: Lanes<L>,
    pub rate: Lanes<L>,
    pub inv_wen_y: Lanes<L>,
    pub gamma: Lanes<L>,
    pub beta: Lanes<L>,
    pub force_limit: Lanes<L>,
    pub inv_lag: Lanes<L>,
    pub lagged: Mask<L>,
}

impl<const L: usize> ModelLanes<L> {
    pub fn gather(models: [&Model; L]) -> Self {
        let f = |get: fn(&Model) -> f64| Lanes(models.map(get));
        ModelLanes {
            mass: f(|m| m.mass),
            inv_mass: f(|m| m.inv_mass),
            stiffness: f(|m| m.stiffness),
            damping: f(|m| m.damping),
            normal_force: f(|m| m.normal_force),
            incline_force: f(|m| m.incline_force),
            fmax: f(|m| m.fmax),
            df: f(|m| m.df),
            rate: f(|m| m.rate),
            inv_wen_y: f(|m| m.inv_wen_y),
            gamma: f(|m| m.gamma),
            beta: f(|m| m.beta),
            force_limit: f(|m| m.force_limit),
            inv_lag: f(|m| m.inv_lag),
            lagged: models.map(|m| m.inv_lag > 0.0),
        }
    }
}

/// [`State`] for L environments.
#[derive(Clone, Copy, Debug, Default)]
pub struct StateLanes<const L: usize> {
    pub x: Lanes<L>,
    pub v: Lanes<L>,
    pub y: Lanes<L>,
    pub f: Lanes<L>,
    pub e_in: Lanes<L>,
    pub e_fric: Lanes<L>,
    pub e_damp: Lanes<L>,
    pub e_ctrl: Lanes<L>,
}

impl<const L: usize> StateLanes<L> {
    pub fn gather(states: [&State; L]) -> Self {
        let f = |get: fn(&State) -> f64| Lanes(states.map(get));
        StateLanes {
            x: f(|s| s.rel_disp),
            v: f(|s| s.rel_vel),
            y: f(|s| s.wen_y),
            f: f(|s| s.actuator_force),
            e_in: f(|s| s.energy.input),
            e_fric: f(|s| s.energy.friction),
            e_damp: f(|s| s.energy.damping),
            e_ctrl: f(|s| s.energy.control),
        }
    }

    pub fn lane(&self, i: usize) -> State {
        State {
            rel_disp: self.x.0[i],
            rel_vel: self.v.0[i],
            wen_y: self.y.0[i],
            actuator_force: self.f.0[i],
            energy: Energy { input: self.e_in.0[i], friction: self.e_fric.0[i], damping: self.e_damp.0[i], control: self.e_ctrl.0[i] },
        }
    }

    #[inline(always)]
    fn advance(&self, r: &StateLanes<L>, h: Lanes<L>) -> StateLanes<L> {
        StateLanes {
            x: self.x + h * r.x,
            v: self.v + h * r.v,
            y: self.y + h * r.y,
            f: self.f + h * r.f,
            e_in: self.e_in + h * r.e_in,
            e_fric: self.e_fric + h * r.e_fric,
            e_damp: self.e_damp + h * r.e_damp,
            e_ctrl: self.e_ctrl + h * r.e_ctrl,
        }
    }
}

/// [`Outputs`] for L environments.
#[derive(Clone, Copy, Debug)]
pub struct OutputsLanes<const L: usize> {
    pub abs_accel: Lanes<L>,
    pub control_force: Lanes<L>,
    pub friction_force: Lanes<L>,
    pub saturated: Mask<L>,
}

/// What drives one substep of L environments: the table acceleration and the (delayed) actuator
/// command at the start, middle and end of the step, and the gain of an instantaneous (undelayed)
/// absolute-acceleration feedback, whose algebraic loop is solved exactly in every RK stage.
#[derive(Clone, Copy, Debug, Default)]
pub struct DriveLanes<const L: usize> {
    pub ground_accel: [Lanes<L>; 3],
    pub command: [Lanes<L>; 3],
    pub instant_gain: Lanes<L>,
    /// `1 / (mass + instant_gain)`, 1/kg (set by [`DriveLanes::set_instant_gain`]).
    pub inv_mass_plus_gain: Lanes<L>,
}

impl<const L: usize> DriveLanes<L> {
    /// Set the instantaneous feedback gain and the reciprocal the algebraic loop needs.
    pub fn set_instant_gain(&mut self, m: &ModelLanes<L>, gain: Lanes<L>) {
        self.instant_gain = gain;
        self.inv_mass_plus_gain = Lanes::splat(1.0) / (m.mass + gain);
    }
}

/// Coefficient of friction, equation (15). For `a|v| > 40` the term `df exp(-a|v|)` is below half an
/// ulp of `fmax` (as `df <= fmax`), so `fmax` is the exactly rounded value.
#[inline(always)]
pub fn mu<const L: usize>(m: &ModelLanes<L>, v: Lanes<L>) -> Lanes<L> {
    let x = m.rate * v.abs();
    let fast = x.gt(Lanes::splat(40.0));
    if fast.iter().all(|f| *f) {
        return m.fmax; // what the select below picks in every lane
    }
    let slow = m.fmax - m.df * (-x).exp_nonpositive();
    Lanes::select(fast, m.fmax, slow)
}

/// A demand at or beyond the limit (a zero demand never saturates, even with a zero limit).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane-wise
fn saturates<const L: usize>(demand: Lanes<L>, lim: Lanes<L>) -> Mask<L> {
    let mut r = [false; L];
    for i in 0..L {
        // `&`, not `&&`: no branch, so the comparison vectorizes.
        r[i] = (demand.0[i] != 0.0) & (demand.0[i].abs() >= lim.0[i]);
    }
    r
}

/// State derivative and instantaneous outputs at state `s` with table acceleration `ag`, command
/// `cmd` (N) and instantaneous acceleration-feedback gain `gain` (kg).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane-wise
fn rates<const L: usize>(m: &ModelLanes<L>, s: &StateLanes<L>, ag: Lanes<L>, cmd: Lanes<L>, gain: Lanes<L>, inv_mg: Lanes<L>) -> (StateLanes<L>, OutputsLanes<L>) {
    let v = s.v;
    let y = s.y;
    let friction = mu(m, v) * m.normal_force * y;
    // Every force on the deck but the actuator's.
    let rest = -(m.damping * v) - m.stiffness * s.x - friction - m.incline_force;
    let lim = m.force_limit;
    // With a lag the force is a state and the command (with feedback on the current acceleration)
    // only drives it. Without, u = clamp(cmd - gain z''), z'' = (rest + u)/m: the unique root.
    // Where every lane takes the same path the other is skipped: each lane's select would pick the
    // same value, so the result is identical either way.
    let any_lag = m.lagged.iter().any(|l| *l);
    let all_lag = m.lagged.iter().all(|l| *l);
    let no_gain = gain.0.iter().all(|g| *g == 0.0);
    let (mut u, mut lag_input, mut saturated) = (s.f, Lanes::splat(0.0), [false; L]);
    if !all_lag {
        let free = if no_gain { cmd } else { Lanes::select(gain.eq(Lanes::splat(0.0)), cmd, (m.mass * cmd - gain * rest) * inv_mg) };
        let u_direct = free.clamp_sym(lim);
        u = Lanes::select(m.lagged, s.f, u_direct);
        lag_input = u_direct;
        saturated = saturates(free, lim);
    }
    if any_lag {
        let demand = if no_gain { cmd } else { cmd - gain * (rest + s.f) * m.inv_mass };
        lag_input = Lanes::select(m.lagged, demand.clamp_sym(lim), lag_input);
        let sat_lag = saturates(demand, lim);
        for i in 0..L {
            if m.lagged[i] {
                saturated[i] = sat_lag[i];
            }
        }
    }
    let abs_accel = (rest + u) * m.inv_mass;
    let r = StateLanes {
        x: v,
        v: abs_accel - ag,
        y: m.inv_wen_y * (v - m.gamma * v.abs() * y * y.abs() - m.beta * v * y * y),
        f: m.inv_lag * (lag_input - u),
        e_in: -(m.mass * ag * v),
        e_fric: friction * v,
        e_damp: m.damping * v * v,
        e_ctrl: u * v,
    };
    (r, OutputsLanes { abs_accel, control_force: u, friction_force: friction, saturated })
}

/// Outputs at `s` without advancing (a sensor reading).
#[inline(always)]
pub fn outputs_lanes<const L: usize>(m: &ModelLanes<L>, s: &StateLanes<L>, ag: Lanes<L>, cmd: Lanes<L>, gain: Lanes<L>) -> OutputsLanes<L> {
    let inv_mg = Lanes::splat(1.0) / (m.mass + gain);
    rates(m, s, ag, cmd, gain, inv_mg).1
}

/// Advance `s` by one step `dt` with the classical fourth-order Runge-Kutta scheme.
///
/// Returns the outputs at the start of the step (the right limit at t), where samples are taken.
/// Allocation-free; this is the only place the equations of motion are integrated.
#[inline(always)]
pub fn substep_lanes<const L: usize>(m: &ModelLanes<L>, s: &mut StateLanes<L>, d: &DriveLanes<L>, dt: f64) -> OutputsLanes<L> {
    let half = Lanes::splat(0.5 * dt);
    let (g, ig) = (d.instant_gain, d.inv_mass_plus_gain);
    let (k1, out) = rates(m, s, d.ground_accel[0], d.command[0], g, ig);
    let (k2, _) = rates(m, &s.advance(&k1, half), d.ground_accel[1], d.command[1], g, ig);
    let (k3, _) = rates(m, &s.advance(&k2, half), d.ground_accel[1], d.command[1], g, ig);
    let (k4, _) = rates(m, &s.advance(&k3, Lanes::splat(dt)), d.ground_accel[2], d.command[2], g, ig);
    let two = Lanes::splat(2.0);
    let sum = StateLanes {
        x: k1.x + two * (k2.x + k3.x) + k4.x,
        v: k1.v + two * (k2.v + k3.v) + k4.v,
        y: k1.y + two * (k2.y + k3.y) + k4.y,
        f: k1.f + two * (k2.f + k3.f) + k4.f,
        e_in: k1.e_in + two * (k2.e_in + k3.e_in) + k4.e_in,
        e_fric: k1.e_fric + two * (k2.e_fric + k3.e_fric) + k4.e_fric,
        e_damp: k1.e_damp + two * (k2.e_damp + k3.e_damp) + k4.e_damp,
        e_ctrl: k1.e_ctrl + two * (k2.e_ctrl + k3.e_ctrl) + k4.e_ctrl,
    };
    *s = s.advance(&sum, Lanes::splat(dt / 6.0));
    out
}

// ---- One environment ------------------------------------------------------------------------------

fn one(o: &OutputsLanes<1>) -> Outputs {
    Outputs { abs_accel: o.abs_accel.0[0], control_force: o.control_force.0[0], friction_force: o.friction_force.0[0], saturated: o.saturated[0] }
}

/// Outputs at state `s` under `ag`, `cmd`, `gain` without advancing (a sensor reading).
pub fn outputs(m: &Model, s: &State, ag: f64, cmd: f64, gain: f64) -> Outputs {
    one(&outputs_lanes(&ModelLanes::gather([m]), &StateLanes::gather([s]), Lanes([ag]), Lanes([cmd]), Lanes([gain])))
}
