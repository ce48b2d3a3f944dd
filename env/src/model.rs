//! The hot loop's data: the constants derived from the parameters ([`Model`]), the integrated state
//! ([`State`]: the deck, the Wen variable, the actuator and sensor states, the work integrals), the
//! outputs of an instant, and each of them over L environments at once ([`ModelLanes`],
//! [`StateLanes`], [`DriveLanes`], [`OutputsLanes`]) for the physics module to integrate.

use crate::lanes::{Lanes, Mask};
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
    pub wen_k_load: Lanes<L>,
    pub wen_k_unload: Lanes<L>,
    pub notch_speed: Lanes<L>,
    pub notch_span: Lanes<L>,
    pub force_limit: Lanes<L>,
    pub inv_lag: Lanes<L>,
    pub servo_w2: Lanes<L>,
    pub servo_2zw: Lanes<L>,
    pub filter_w2: Lanes<L>,
    pub filter_2zw: Lanes<L>,
    pub stroke: Lanes<L>,
    pub stop_stiffness: Lanes<L>,
    pub stop_beta: Lanes<L>,
    /// A lane with a displacement restraint.
    pub stopped: Mask<L>,
    pub lagged: Mask<L>,
    pub servoed: Mask<L>,
    /// The force is the delayed command itself (no servo loop, no lag).
    pub direct: Mask<L>,
    pub filtered: Mask<L>,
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
            wen_k_load: f(|m| m.wen_k_load),
            wen_k_unload: f(|m| m.wen_k_unload),
            notch_speed: f(|m| m.notch_speed),
            notch_span: f(|m| m.notch_span),
            force_limit: f(|m| m.force_limit),
            inv_lag: f(|m| m.inv_lag),
            servo_w2: f(|m| m.servo_w2),
            servo_2zw: f(|m| m.servo_2zw),
            filter_w2: f(|m| m.filter_w2),
            filter_2zw: f(|m| m.filter_2zw),
            stroke: f(|m| m.stroke),
            stop_stiffness: f(|m| m.stop_stiffness),
            stop_beta: f(|m| m.stop_beta),
            stopped: models.map(|m| m.stop_stiffness > 0.0),
            lagged: models.map(|m| m.inv_lag > 0.0),
            servoed: models.map(|m| m.servo_w2 > 0.0),
            direct: models.map(|m| !m.force_is_state()),
            filtered: models.map(|m| m.filtered()),
        }
    }
}

/// The one table of [`State`]'s numbers and their [`StateLanes`] fields (lane field: state path):
/// `StateLanes`, its `gather`, `lane` and `set_lane`, the `each_state!` map and `State::is_finite`
/// are all made from it, so a state added here is carried everywhere.
macro_rules! state_fields {
    ($then:ident $($extra:tt)*) => {
        $then! {
            [$($extra)*]
            x: rel_disp, v: rel_vel, y: wen_y, f: actuator_force, sf: servo_force, sr: servo_rate,
            af: accel_measured, ar: accel_measured_rate, gf: ground_measured, gr: ground_measured_rate,
            e_in: energy.input, e_fric: energy.friction, e_damp: energy.damping, e_ctrl: energy.control,
            e_stop: energy.restraint,
        }
    };
}

/// [`StateLanes`] and its mapping to and from [`State`], from the table in `state_fields!`.
macro_rules! state_lanes {
    ([] $($lane:ident: $($path:ident).+,)*) => {
        /// [`State`] for L environments.
        #[derive(Clone, Copy, Debug, Default)]
        pub struct StateLanes<const L: usize> {
            $(pub $lane: Lanes<L>,)*
        }

        impl State {
            /// Whether every number of the state is finite.
            pub fn is_finite(&self) -> bool {
                true $(&& self.$($path).+.is_finite())*
            }
        }

        impl<const L: usize> StateLanes<L> {
            pub fn gather(states: [&State; L]) -> Self {
                StateLanes { $($lane: Lanes(states.map(|s| s.$($path).+)),)* }
            }

            pub fn lane(&self, i: usize) -> State {
                let mut s = State::default();
                $(s.$($path).+ = self.$lane.0[i];)*
                s
            }

            /// Lane `i` set to `one`'s only lane.
            #[inline(always)]
            pub fn set_lane(&mut self, i: usize, one: &State) {
                $(self.$lane.0[i] = one.$($path).+;)*
            }
        }
    };
}
state_fields!(state_lanes);

/// Every number of [`State`] is in `state_fields!`'s table: a field added to `State` but not to the
/// table fails to compile here (it would otherwise be zeroed by `lane` and skipped by `is_finite`).
macro_rules! state_size_check {
    ([] $($lane:ident: $($path:ident).+,)*) => {
        const _: () = assert!(std::mem::size_of::<State>() == std::mem::size_of::<f64>() * [$(stringify!($lane)),*].len(), "a State field is missing from state_fields!");
    };
}
state_fields!(state_size_check);

/// A [`StateLanes`] with every field `$e`, `$f` being the field's getter (`|s| s.x`, ...), from
/// `state_fields!`'s table.
macro_rules! each_state_of {
    ([|$f:ident| $e:expr] $($lane:ident: $($path:ident).+,)*) => {
        StateLanes { $($lane: { let $f = |s: &StateLanes<L>| s.$lane; $e },)* }
    };
}

/// Apply `$e` to every field of [`StateLanes`] (the motion, the actuator and sensor states, the
/// work): `each_state!(|get| get(a) + get(b))`.
macro_rules! each_state {
    (|$f:ident| $e:expr) => {
        state_fields!(each_state_of |$f| $e)
    };
}

impl<const L: usize> StateLanes<L> {
    /// `a` in the lanes of `mask`, `b` elsewhere.
    #[inline(always)]
    pub fn select(mask: Mask<L>, a: &StateLanes<L>, b: &StateLanes<L>) -> StateLanes<L> {
        each_state!(|get| Lanes::select(mask, get(a), get(b)))
    }

    /// `self + h r`, field by field (an RK stage).
    #[inline(always)]
    pub fn advance(&self, r: &StateLanes<L>, h: Lanes<L>) -> StateLanes<L> {
        each_state!(|get| get(self) + h * get(r))
    }

    /// RK4's weighted sum of its four rates, `k1 + two (k2 + k3) + k4`, field by field.
    #[inline(always)]
    pub fn rk4_sum(k1: &StateLanes<L>, k2: &StateLanes<L>, k3: &StateLanes<L>, k4: &StateLanes<L>, two: Lanes<L>) -> StateLanes<L> {
        each_state!(|get| get(k1) + two * (get(k2) + get(k3)) + get(k4))
    }
}

/// [`Outputs`] for L environments.
#[derive(Clone, Copy, Debug)]
pub struct OutputsLanes<const L: usize> {
    pub abs_accel: Lanes<L>,
    pub control_force: Lanes<L>,
    pub friction_force: Lanes<L>,
    pub saturated: Mask<L>,
    pub accel_measured: Lanes<L>,
}

/// What drives one substep of L environments: the table acceleration and the (delayed) actuator
/// command at the start, middle and end of the step, and the undelayed parts of an in-loop law (zero
/// delay): a gain on the absolute acceleration and the virtual spring on the displacement, evaluated
/// at every RK stage. On the true acceleration with the force direct, that gain is an algebraic loop,
/// solved exactly; on a filtered measurement (a state) it is not.
#[derive(Clone, Copy, Debug, Default)]
pub struct DriveLanes<const L: usize> {
    pub ground_accel: [Lanes<L>; 3],
    pub command: [Lanes<L>; 3],
    /// Undelayed gain on the true z'' (unfiltered lanes), kg.
    pub instant_gain: Lanes<L>,
    /// Undelayed gain on the filtered measurement of z'' (filtered lanes), kg.
    pub measured_gain: Lanes<L>,
    /// Undelayed virtual spring stiffness, N/m.
    pub instant_spring: Lanes<L>,
    /// `1 / (mass + instant_gain)`, 1/kg (set by [`DriveLanes::set_instant`]).
    pub inv_mass_plus_gain: Lanes<L>,
}

impl<const L: usize> DriveLanes<L> {
    /// Lane `i` alone.
    pub fn lane(&self, i: usize) -> DriveLanes<1> {
        let one = |x: Lanes<L>| Lanes([x.0[i]]);
        DriveLanes {
            ground_accel: self.ground_accel.map(one),
            command: self.command.map(one),
            instant_gain: one(self.instant_gain),
            measured_gain: one(self.measured_gain),
            instant_spring: one(self.instant_spring),
            inv_mass_plus_gain: one(self.inv_mass_plus_gain),
        }
    }

    /// Lanes gathered from one-lane drives: lane `k` is `ones[k]`'s.
    pub fn gather(ones: [DriveLanes<1>; L]) -> DriveLanes<L> {
        let f = |get: fn(&DriveLanes<1>) -> Lanes<1>| Lanes(std::array::from_fn(|k| get(&ones[k]).0[0]));
        DriveLanes {
            ground_accel: [f(|o| o.ground_accel[0]), f(|o| o.ground_accel[1]), f(|o| o.ground_accel[2])],
            command: [f(|o| o.command[0]), f(|o| o.command[1]), f(|o| o.command[2])],
            instant_gain: f(|o| o.instant_gain),
            measured_gain: f(|o| o.measured_gain),
            instant_spring: f(|o| o.instant_spring),
            inv_mass_plus_gain: f(|o| o.inv_mass_plus_gain),
        }
    }

    /// Set the undelayed law (acceleration gain, kg; virtual spring, N/m) and the reciprocal the
    /// algebraic loop needs.
    pub fn set_instant(&mut self, m: &ModelLanes<L>, gain: Lanes<L>, spring: Lanes<L>) {
        let zero = Lanes::splat(0.0);
        self.instant_gain = Lanes::select(m.filtered, zero, gain);
        self.measured_gain = Lanes::select(m.filtered, gain, zero);
        self.instant_spring = spring;
        self.inv_mass_plus_gain = Lanes::splat(1.0) / (m.mass + self.instant_gain);
    }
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
