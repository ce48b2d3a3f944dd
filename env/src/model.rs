//! The hot loop's data: the constants derived from the parameters ([`Model`]), the integrated state
//! ([`State`]: the deck, the Wen variable, the actuator and sensor states, the work integrals), the
//! outputs of an instant (each over L environments at once in the `model_lanes` module, for the
//! physics module to integrate).

use crate::params::{BridgeParams, BUTTERWORTH_DAMPING};
use crate::wen;

/// The longest substep a physics step is retaken in where its velocity changes sign (`wen_map = 1`;
/// see the physics module's `substep_wen_lanes`), s: a 2 ms step is retaken as 4 substeps, a 1 ms
/// step as 2 (at least 2); also the most substeps a step that crosses the notch is
/// (`retake_substeps`). Chosen by the
/// accuracy benchmark's 36 cases, when both kinds of retake took as many: 8 substeps
/// at either step size held the same worst errors (0.077 % at 2 ms, 0.019 % at 1 ms) as 0.5 ms
/// substeps (0.072 %, 0.016 %), at up to 1.5x the cost under a policy's jittery commands (every
/// reversal is retaken); 1 ms substeps left 2 ms steps 0.72 % off (a peak displacement at 0.2 g).
pub const REVERSAL_SUBSTEP_S: f64 = 5.0e-4;

/// The substeps a step of `dt` is retaken as (see [`REVERSAL_SUBSTEP_S`]).
pub fn reversal_substeps(dt: f64) -> usize {
    substeps_of(dt, REVERSAL_SUBSTEP_S)
}

/// The fewest substeps, at least 2, none longer than `longest` (s), that a step of `dt` splits into.
fn substeps_of(dt: f64, longest: f64) -> usize {
    ((dt / longest) * (1.0 - 1e-9)).ceil().max(2.0) as usize
}

/// The longest substep a physics step in the displacement restraint's contact is retaken in
/// (`wen_map = 1`), s: a 1 ms step as 10 substeps. The stop's force has a kink where the contact
/// begins and ends, which a substep containing it integrates to first order: at the reversals'
/// 0.5 ms, Sylmar at 1.0 g under the law at delay 0 (two contacts) read its peak acceleration 0.24 %
/// low at 1 ms and 2 ms alike. Contacts last tens of milliseconds and are rare, so the cost is small.
pub const CONTACT_SUBSTEP_S: f64 = 1.0e-4;

/// The substeps a step of `dt` in the restraint's contact is retaken as (see [`CONTACT_SUBSTEP_S`]).
pub fn contact_substeps(dt: f64) -> usize {
    substeps_of(dt, CONTACT_SUBSTEP_S)
}

/// A step is in friction's notch when its speed falls below this many `1 / a` (`mu` is within
/// `df e^-4` of `fmax` above it). Chosen by the convergence study (docs/MODEL.md): at 2 ms steps, 1
/// and 2 left peaks next to the notch 0.15 % off, where `mu(v)` bends on a scale a step does not
/// resolve; 3 and 4 hold every metric within 0.06 %.
pub const NOTCH_WIDTHS: f64 = 4.0;

/// A step in the notch is retaken only where its velocities span more than this many `1 / a`: a
/// stuck deck creeps through the notch for seconds with tiny changes of `v`, and retaking all of it
/// multiplied the cost by ten at 0.4 g. In the creep, `mu`'s slope `df a` acts as a damping of rate
/// `N df a / m` (370 1/s): at 2 ms steps 0.5 left a 2.75 mm peak displacement at 0.2 g 1.7 % off,
/// 0.25 holds 0.1 % (at 1 ms both hold 0.02 %). A step that spans more is retaken in substeps that
/// each span about this much (`retake_substeps`).
pub const NOTCH_SPAN: f64 = 0.25;

/// Constants derived from [`BridgeParams`] for the hot loop. Plain `Copy` data.
#[derive(Clone, Copy, Debug)]
pub struct Model {
    /// Deck mass, kg.
    pub mass: f64,
    /// 1 / mass, 1/kg.
    pub inv_mass: f64,
    /// Stiffness of the physical recentering spring acting on the deck, N/m (0 when the spring is
    /// virtual, through the actuator).
    pub stiffness: f64,
    /// Stiffness of the virtual spring the controller adds to the actuator command, N/m (0 when the
    /// spring is physical).
    pub virtual_stiffness: f64,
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
    /// y from its exact map along the displacement (`wen_map = 1`), not integrated by RK4.
    pub wen_map: bool,
    /// `sqrt(beta + gamma)` and `sqrt(gamma - beta)` (see [`wen::advance_lanes`]).
    pub wen_k_load: f64,
    pub wen_k_unload: f64,
    /// Substeps a step that reversed is retaken as ([`reversal_substeps`]); the most a step that
    /// crossed the notch is (`retake_substeps`).
    pub reversal_substeps: usize,
    /// Substeps a step in the restraint's contact is retaken as ([`contact_substeps`]).
    pub contact_substeps: usize,
    /// Velocities below this are in friction's notch ([`NOTCH_WIDTHS`] `/ a`, m/s; 0 without one).
    pub notch_speed: f64,
    /// [`NOTCH_SPAN`] `/ a`, m/s: a step whose velocities span more than this in the notch crosses
    /// `mu(v)`'s steep part faster than the step resolves (infinite without a notch).
    pub notch_span: f64,
    /// Actuator force limit, N.
    pub force_limit: f64,
    /// 1 / lag time constant, 1/s; 0 means no lag (force follows the command at once).
    pub inv_lag: f64,
    /// Servo loop: natural frequency squared, 1/s^2, and `2 zeta omega`, 1/s (both 0: no loop).
    pub servo_w2: f64,
    pub servo_2zw: f64,
    /// The servo valve's overlap, N of force error (0: a linear loop), its flow gain within it
    /// relative to the full gain, and the loop's flow rate `w / (2 zeta)`, 1/s (the actuator module's valve).
    pub valve_overlap: f64,
    pub valve_leak: f64,
    pub valve_flow: f64,
    /// Load-cell filter on the recorded force: natural frequency squared, 1/s^2, and `2 zeta omega`, 1/s (both 0: none).
    pub load_cell_w2: f64,
    pub load_cell_2zw: f64,
    /// Accelerometer filter: natural frequency squared, 1/s^2, and `2 zeta omega`, 1/s (both 0: none).
    pub filter_w2: f64,
    pub filter_2zw: f64,
    /// The stroke, where the displacement restraint begins, m.
    pub stroke: f64,
    /// The restraint's stiffness, N/m (0: no stop), and its Hunt-Crossley damping factor, s/m.
    pub stop_stiffness: f64,
    pub stop_beta: f64,
}

impl Model {
    pub fn new(p: &BridgeParams) -> Model {
        let mass = p.mass_kg();
        let omega = 2.0 * std::f64::consts::PI / p.period_s;
        let theta = p.incline_deg.to_radians();
        let k = mass * omega * omega;
        let virtual_spring = p.spring_through_actuator == 1.0;
        let (servo_w2, servo_2zw) = second_order(p.servo_freq_hz, p.servo_damping_ratio);
        let (filter_w2, filter_2zw) = second_order(p.accel_filter_hz, BUTTERWORTH_DAMPING);
        let (load_cell_w2, load_cell_2zw) = second_order(p.load_cell_filter_hz, BUTTERWORTH_DAMPING);
        let valved = servo_w2 > 0.0 && p.valve_overlap_n > 0.0;
        let (wen_k_load, wen_k_unload) = wen::rates(p.wen_beta, p.wen_gamma);
        Model {
            mass,
            inv_mass: 1.0 / mass,
            stiffness: if virtual_spring { 0.0 } else { k },
            virtual_stiffness: if virtual_spring { k } else { 0.0 },
            damping: 2.0 * p.damping_ratio * omega * mass,
            normal_force: p.weight_n * theta.cos(),
            incline_force: p.weight_n * theta.sin(),
            fmax: p.fmax,
            df: p.df,
            rate: p.friction_rate_s_per_m,
            inv_wen_y: 1.0 / p.wen_y_m,
            gamma: p.wen_gamma,
            beta: p.wen_beta,
            wen_map: p.wen_map == 1.0,
            wen_k_load,
            wen_k_unload,
            reversal_substeps: reversal_substeps(p.physics_dt_s),
            contact_substeps: contact_substeps(p.physics_dt_s),
            notch_speed: if p.friction_rate_s_per_m > 0.0 { NOTCH_WIDTHS / p.friction_rate_s_per_m } else { 0.0 },
            notch_span: if p.friction_rate_s_per_m > 0.0 { NOTCH_SPAN / p.friction_rate_s_per_m } else { f64::INFINITY },
            force_limit: p.force_limit_n,
            inv_lag: if p.actuator_lag_s > 0.0 { 1.0 / p.actuator_lag_s } else { 0.0 },
            servo_w2,
            servo_2zw,
            valve_overlap: if valved { p.valve_overlap_n } else { 0.0 },
            valve_leak: if valved { p.valve_leak_ratio } else { 1.0 },
            valve_flow: if valved { servo_w2 / servo_2zw } else { 0.0 },
            load_cell_w2,
            load_cell_2zw,
            filter_w2,
            filter_2zw,
            stroke: p.stroke_limit_m,
            stop_stiffness: p.stop_stiffness_n_per_m,
            stop_beta: p.stop_damping_s_per_m,
        }
    }

    /// The restraint's penetration at `x`: how far `|x|` is beyond the stroke, signed as `x` (0
    /// within the stroke or without a stop), m.
    pub fn stop_penetration(&self, x: f64) -> f64 {
        if self.stop_stiffness > 0.0 {
            x - x.clamp(-self.stroke, self.stroke)
        } else {
            0.0
        }
    }

    /// Whether the actuator force is a state (servo loop or lag) rather than the delayed command itself.
    pub fn force_is_state(&self) -> bool {
        self.servo_w2 > 0.0 || self.inv_lag > 0.0
    }

    /// Whether the accelerometers are filtered.
    pub fn filtered(&self) -> bool {
        self.filter_w2 > 0.0
    }

    /// Whether the load cells' reading of the force is filtered.
    pub fn load_cell_filtered(&self) -> bool {
        self.load_cell_w2 > 0.0
    }

    /// Whether the servo loop has a valve overlap (an amplitude-dependent loop).
    pub fn valved(&self) -> bool {
        self.valve_overlap > 0.0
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
    /// Work dissipated by the displacement restraint's dashpot, `int c_stop v^2 dt` over its contacts.
    pub restraint: f64,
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
    /// Force of the servo loop (its output, before the lag), N; unused without the loop.
    pub servo_force: f64,
    /// Rate of the servo loop's force, N/s.
    pub servo_rate: f64,
    /// Measured (filtered) absolute deck acceleration, m/s^2, and its rate; unused without the filter.
    pub accel_measured: f64,
    pub accel_measured_rate: f64,
    /// Measured (filtered) table acceleration, m/s^2, and its rate; unused without the filter.
    pub ground_measured: f64,
    pub ground_measured_rate: f64,
    /// The load cells' (filtered) reading of the actuator force, N, and its rate; unused without the filter.
    pub force_measured: f64,
    pub force_measured_rate: f64,
    pub energy: Energy,
}

impl State {
    /// Kinetic + (physical) spring + gravity potential + the restraint's elastic energy (relative
    /// frame), J. A virtual spring's work is the actuator's, in `energy.control`.
    pub fn stored_energy(&self, m: &Model) -> f64 {
        let pen = m.stop_penetration(self.rel_disp);
        0.5 * m.mass * self.rel_vel * self.rel_vel
            + 0.5 * m.stiffness * self.rel_disp * self.rel_disp
            + m.incline_force * self.rel_disp
            + 0.5 * m.stop_stiffness * pen * pen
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
    /// Absolute deck acceleration as the accelerometer measures it (filtered), m/s^2.
    pub accel_measured: f64,
    /// The actuator force as the load cells record it (filtered), N.
    pub force_measured: f64,
}

/// Coefficients `(w^2, 2 zeta w)` of a second-order system of natural frequency `freq_hz`; `(0, 0)`
/// for `freq_hz = 0` (the stage is off).
pub fn second_order(freq_hz: f64, zeta: f64) -> (f64, f64) {
    if freq_hz > 0.0 {
        let w = 2.0 * std::f64::consts::PI * freq_hz;
        (w * w, 2.0 * zeta * w)
    } else {
        (0.0, 0.0)
    }
}
