//! The hot loop's data over L environments at once: [`crate::model`]'s constants, state, outputs
//! and the drive of one substep, each as lanes.
//!
//! Everything here is written once, over `Lanes<L>`: the single env runs it with L = 1, the batch
//! engine with L = 4, and every lane computes exactly what one lane would (see `lanes`).

use crate::lanes::{Lanes, Mask};
use crate::model::{Model, State};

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
    pub valve_overlap: Lanes<L>,
    pub valve_leak: Lanes<L>,
    pub valve_flow: Lanes<L>,
    pub load_cell_w2: Lanes<L>,
    pub load_cell_2zw: Lanes<L>,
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
    pub valved: Mask<L>,
    pub load_cell_filtered: Mask<L>,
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
            valve_overlap: f(|m| m.valve_overlap),
            valve_leak: f(|m| m.valve_leak),
            valve_flow: f(|m| m.valve_flow),
            load_cell_w2: f(|m| m.load_cell_w2),
            load_cell_2zw: f(|m| m.load_cell_2zw),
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
            valved: models.map(|m| m.valved()),
            load_cell_filtered: models.map(|m| m.load_cell_filtered()),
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
            lf: force_measured, lr: force_measured_rate,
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

/// [`crate::model::Outputs`] for L environments.
#[derive(Clone, Copy, Debug)]
pub struct OutputsLanes<const L: usize> {
    pub abs_accel: Lanes<L>,
    pub control_force: Lanes<L>,
    pub friction_force: Lanes<L>,
    pub saturated: Mask<L>,
    pub accel_measured: Lanes<L>,
    pub force_measured: Lanes<L>,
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

