//! One episode: a ground motion plus a free-vibration tail, advanced one control period at a time.
//!
//! Data flow inside [`Episode::step`]:
//! `action (ZOH over control_dt)` [+ in-loop law on the measured acceleration, + virtual spring] ->
//! `delay line (physics-step resolution)` -> `physics::substep_lanes x n_sub` (servo loop, lag, limit,
//! deck, accelerometer filters) -> `metrics / cost samples` -> `sensors (+ noise)` -> `observation`.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::actuator::{equivalent_delay_s, DelayLine};
use crate::controller::Controller;
use crate::ground::GroundMotion;
use crate::params::BridgeParams;
use crate::lanes::Lanes;
use crate::physics::{self, DriveLanes, Energy, Model, ModelLanes, Outputs, State, StateLanes};
use crate::units::G;

/// How observations are scaled. Every entry ends up O(1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObsConfig {
    /// Number of past commands included (most recent first); set it to `ceil(max_delay / control_dt)`
    /// so every command still in the delay line is observed (default: 5).
    pub n_pending: usize,
    /// Relative velocity scale, m/s (default: 0.5).
    pub vel_scale_m_s: f64,
    /// Delay scale, s (default: 0.1).
    pub delay_scale_s: f64,
}

impl Default for ObsConfig {
    fn default() -> Self {
        ObsConfig { n_pending: 5, vel_scale_m_s: 0.5, delay_scale_s: 0.1 }
    }
}

/// Number of measured entries at the start of the observation, before the pending commands.
pub const OBS_MEASURED: usize = 6;

/// Names of the measured entries of the observation, in order, with their scaling: the deck's
/// absolute acceleration / g, the relative displacement / stroke limit, the relative velocity /
/// `vel_scale_m_s`, the table acceleration / g, the actuator force / force limit, the equivalent
/// delay / `delay_scale_s`. Pending commands follow (most recent first).
pub const OBS_FIELDS: [&str; OBS_MEASURED] = ["abs_accel_g", "rel_disp_stroke", "rel_vel_scaled", "ground_accel_g", "control_force_limit", "equivalent_delay_scaled"];

/// Names of [`Episode::signals`], SI: time s, abs_accel m/s^2, rel_disp m, rel_vel m/s,
/// ground_accel m/s^2, control_force N, friction_force N, wen_y.
pub const SIGNALS: [&str; N_SIGNALS] = ["time", "abs_accel", "rel_disp", "rel_vel", "ground_accel", "control_force", "friction_force", "wen_y"];
pub const N_SIGNALS: usize = 8;

/// Sensor ranges of the measured entries, in their scaled units (accel g, disp/stroke, vel/scale,
/// table g, force/limit, delay/scale); readings are clipped to `[-high, high]` (`[0, high]` for the
/// delay). Pending commands are within [-1, 1] by construction.
pub const OBS_HIGH: [f32; OBS_MEASURED] = [10.0, 2.0, 10.0, 10.0, 1.0, 100.0];

impl ObsConfig {
    pub fn size(&self) -> usize {
        OBS_MEASURED + self.n_pending
    }
}

/// Weights of the instantaneous cost, in the form of the paper's `J(t) = z'^T Q z' + R u^2` on
/// normalized signals: `w_accel (z''/g)^2 + w_disp (x/stroke)^2 + w_force (u/W)^2`, averaged over the
/// control period at physics resolution, `u` the control force (the actuator's force beyond the
/// ideal recentering spring `-k x`, when the spring is virtual). The reward is minus that cost.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardWeights {
    /// Weight on (absolute deck acceleration / g)^2 (default: 1).
    pub accel: f64,
    /// Weight on (relative displacement / stroke limit)^2 (default: 1).
    pub disp: f64,
    /// Weight on (control force / weight)^2 (default: 1/0.6 = 1.667, the ratio `R m^2 / Q22` at the
    /// paper's Q22 = 100.62: with it, the undelayed instantaneous optimum is the paper's law).
    pub force: f64,
    /// Penalty per remaining control step when the episode terminates early (default: 1, the cost of
    /// 1 g of acceleration held for the rest of the episode), so ending early never pays.
    pub termination_per_step: f64,
    /// Weight on each *rise* of the episode's peak |absolute deck acceleration| / g (default: 0). The
    /// rises sum to the episode's peak, so the return then holds `-peak_accel * peak/g`: the
    /// benchmark's peak criterion itself, paid when the peak is made.
    pub peak_accel: f64,
    /// Weight on each rise of the episode's peak |relative displacement| / stroke limit (default: 0).
    pub peak_disp: f64,
    /// Weight on `(|z''| / (accel_high_ref_g g))^accel_high_power` (default: 0): a Markov cost that is
    /// negligible below the reference and steep above it, so it targets the peaks that the squared
    /// term averages away (a high-order norm tends to the maximum).
    pub accel_high: f64,
    /// Reference acceleration of `accel_high`, g (default: 0.2, about the passive system's peak).
    pub accel_high_ref_g: f64,
    /// Exponent of `accel_high` (default: 8).
    pub accel_high_power: f64,
    /// Weight on (change of the external command from the previous step / weight W)^2, once per
    /// control step (default: 0). A held command that jumps by du jumps the deck acceleration by
    /// du/m when it arrives, so this is the squared acceleration jump (in g) a policy causes itself.
    pub command_rate: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        RewardWeights { accel: 1.0, disp: 1.0, force: 1.0 / 0.6, termination_per_step: 1.0, peak_accel: 0.0, peak_disp: 0.0,
            accel_high: 0.0, accel_high_ref_g: 0.2, accel_high_power: 8.0, command_rate: 0.0 }
    }
}

/// Episode-level options besides the physics.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EpisodeConfig {
    pub obs: ObsConfig,
    pub reward: RewardWeights,
    /// End the episode (terminated) when |relative displacement| exceeds the stroke (default: true).
    pub stop_at_stroke: bool,
    /// Record time histories at the control rate (default: false).
    pub record_history: bool,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        EpisodeConfig { obs: ObsConfig::default(), reward: RewardWeights::default(), stop_at_stroke: true, record_history: false }
    }
}

impl EpisodeConfig {
    pub fn validate(&self) -> Result<(), String> {
        let r = &self.reward;
        for (name, v) in [("reward.accel", r.accel), ("reward.disp", r.disp), ("reward.force", r.force), ("reward.termination_per_step", r.termination_per_step), ("reward.peak_accel", r.peak_accel), ("reward.peak_disp", r.peak_disp), ("reward.accel_high", r.accel_high), ("reward.command_rate", r.command_rate)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("`{name}` = {v} must be a finite number >= 0"));
            }
        }
        for (name, v) in [("obs.vel_scale_m_s", self.obs.vel_scale_m_s), ("obs.delay_scale_s", self.obs.delay_scale_s)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("`{name}` = {v} must be a finite number > 0"));
            }
        }
        for (name, v) in [("reward.accel_high_ref_g", r.accel_high_ref_g), ("reward.accel_high_power", r.accel_high_power)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("`{name}` = {v} must be a finite number > 0"));
            }
        }
        if self.obs.n_pending > 10_000 {
            return Err(format!("`obs.n_pending` = {} must be <= 10000", self.obs.n_pending));
        }
        Ok(())
    }
}

/// Sensor readings at a control instant, SI (what the paper's computer measured, plus the table
/// accelerometer and the load cells).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Sensors {
    pub abs_accel: f64,
    pub rel_disp: f64,
    pub rel_vel: f64,
    pub ground_accel: f64,
    pub control_force: f64,
}

/// Time histories sampled at the end of every control period.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct History {
    pub time: Vec<f64>,
    pub ground_accel: Vec<f64>,
    pub abs_accel: Vec<f64>,
    /// The deck acceleration as the accelerometer measures it (filtered; equal to `abs_accel` without the filter).
    pub abs_accel_measured: Vec<f64>,
    pub rel_disp: Vec<f64>,
    pub rel_vel: Vec<f64>,
    pub control_force: Vec<f64>,
    pub wen_y: Vec<f64>,
}

/// Episode summary, SI units.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct EpisodeMetrics {
    /// Peak |z''| over all physics steps, m/s^2 (the benchmark quantity: the true acceleration).
    pub peak_abs_accel: f64,
    /// Peak |z''| as the accelerometer measures it (after its filter), m/s^2.
    pub peak_abs_accel_measured: f64,
    /// RMS of z'' over the last 5 s of the free-vibration tail (the whole tail if shorter; 0 without
    /// a tail), m/s^2. A sustained limit cycle or an instability shows up here.
    pub tail_rms_abs_accel: f64,
    /// RMS of z'' over the duration of the record (tail excluded), m/s^2.
    pub rms_abs_accel: f64,
    /// Peak |x|, m.
    pub peak_rel_disp: f64,
    /// Peak |v|, m/s.
    pub peak_rel_vel: f64,
    /// Permanent offset: mean x over the last second of the simulation (the end of the tail), m.
    pub residual_disp: f64,
    /// Peak |u|, N.
    pub peak_force: f64,
    /// Peak |u| / weight.
    pub peak_force_over_weight: f64,
    /// Fraction of physics steps in which the demanded force reached or exceeded the limit.
    pub saturated_fraction: f64,
    /// Peak |table acceleration| of the (scaled) record, m/s^2.
    pub pga: f64,
    /// Work terms at the end, J.
    pub energy: Energy,
    /// Kinetic + spring + gravity energy at the end, J.
    pub energy_stored: f64,
    /// |stored + friction + damping - input - control| / |input|.
    pub energy_balance_error: f64,
    /// Simulated time, s.
    pub duration: f64,
    /// The transport delay actually simulated (rounded to the physics step), s.
    pub delay: f64,
    /// The equivalent delay of the actuator chain (phase slope over 0.5-5 Hz, with the control
    /// period's hold), s: see [`crate::actuator::equivalent_delay_s`].
    pub equivalent_delay: f64,
    /// |x| exceeded the stroke limit at some time.
    pub stroke_exceeded: bool,
    /// The integration produced a non-finite or unbounded state; the run stopped there.
    pub diverged: bool,
    /// Control steps taken.
    pub steps: usize,
}

/// What one control step reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepResult {
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub diverged: bool,
    pub stroke_exceeded: bool,
}

#[derive(Clone, Copy, Debug, Default)]
struct Accum {
    peak_accel: f64,
    peak_accel_measured: f64,
    tail_sum_sq: f64,
    n_tail: u64,
    sum_sq_accel: f64,
    n_rms: u64,
    peak_disp: f64,
    peak_vel: f64,
    peak_force: f64,
    n_saturated: u64,
    n_samples: u64,
    residual_sum: f64,
    n_residual: u64,
    /// The peaks already paid for by the peak terms of the reward.
    paid_peak_accel: f64,
    paid_peak_disp: f64,
}

/// A running episode. Built once per reset; stepping never allocates (unless recording history).
#[derive(Clone, Debug)]
pub struct Episode {
    params: BridgeParams,
    config: EpisodeConfig,
    model: Model,
    motion: GroundMotion,
    gain: f64,
    dt: f64,
    /// physics_dt / record dt: record samples per physics step.
    samples_per_step: f64,
    n_sub: usize,
    n_delay: usize,
    n_steps: usize,
    record_steps: f64,
    residual_from: u64,
    /// First physics step of the tail window of `tail_rms_abs_accel`.
    tail_from: u64,
    /// The actuator chain's equivalent delay, s.
    equivalent_delay: f64,
    state: State,
    substep: u64,
    step_index: usize,
    action: f64,
    ext_line: DelayLine,
    /// The *measured* deck acceleration at physics-step boundaries (for the delayed in-loop law).
    acc_line: DelayLine,
    /// The relative displacement at physics-step boundaries (for the delayed virtual spring).
    x_line: DelayLine,
    actions: DelayLine,
    left_cmd: f64,
    /// The command-rate cost of the current step (see [`RewardWeights::command_rate`]).
    rate_cost: f64,
    sensors: Sensors,
    true_out: Outputs,
    acc: Accum,
    rng: ChaCha8Rng,
    noise: Option<(Normal<f64>, Normal<f64>, Normal<f64>)>,
    done: bool,
    diverged: bool,
    stroke_exceeded: bool,
    history: Option<History>,
}

impl Episode {
    /// Start an episode at rest. `seed` drives the sensor noise only.
    pub fn new(params: BridgeParams, motion: GroundMotion, controller: Controller, config: EpisodeConfig, seed: u64) -> Result<Episode, String> {
        params.validate().map_err(|e| e.to_string())?;
        controller.validate()?;
        config.validate()?;
        let motion = GroundMotion::new(motion.name, motion.dt, motion.accel).map_err(|e| e.to_string())?;
        let dt = params.physics_dt_s;
        let n_sub = params.substeps_per_control();
        let n_delay = params.delay_steps();
        let total = motion.duration() + params.tail_s;
        let n_steps = ((total / params.control_dt_s) - 1e-9).ceil().max(1.0) as usize;
        let total_sub = (n_steps * n_sub) as u64;
        let last_second = (1.0 / dt).round() as u64;
        let record_steps = motion.duration() / dt;
        let tail_window = (params.tail_s.min(5.0) / dt).round() as u64;
        let tail_from = total_sub.saturating_sub(tail_window).max(record_steps.ceil() as u64);
        let noise = if params.accel_noise_m_s2 > 0.0 || params.disp_noise_m > 0.0 || params.vel_noise_m_s > 0.0 {
            let n = |s: f64| Normal::new(0.0, s).map_err(|e| e.to_string());
            Some((n(params.accel_noise_m_s2)?, n(params.disp_noise_m)?, n(params.vel_noise_m_s)?))
        } else {
            None
        };
        let history = config.record_history.then(|| {
            let mut h = History::default();
            for v in [&mut h.time, &mut h.ground_accel, &mut h.abs_accel, &mut h.abs_accel_measured, &mut h.rel_disp, &mut h.rel_vel, &mut h.control_force, &mut h.wen_y] {
                v.reserve_exact(n_steps + 1);
            }
            h
        });
        let mut ep = Episode {
            model: Model::new(&params),
            gain: controller.gain_kg(),
            dt,
            samples_per_step: dt / motion.dt,
            n_sub,
            n_delay,
            n_steps,
            record_steps,
            residual_from: total_sub.saturating_sub(last_second),
            tail_from,
            equivalent_delay: equivalent_delay_s(&params),
            state: State::default(),
            substep: 0,
            step_index: 0,
            action: 0.0,
            ext_line: DelayLine::new(n_delay),
            acc_line: DelayLine::new(n_delay),
            x_line: DelayLine::new(n_delay),
            actions: DelayLine::new(config.obs.n_pending),
            left_cmd: 0.0,
            rate_cost: 0.0,
            sensors: Sensors::default(),
            true_out: Outputs::default(),
            acc: Accum::default(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            noise,
            done: false,
            diverged: false,
            stroke_exceeded: false,
            history,
            params,
            config,
            motion,
        };
        ep.read_sensors();
        Ok(ep)
    }

    pub fn params(&self) -> &BridgeParams {
        &self.params
    }
    pub fn motion(&self) -> &GroundMotion {
        &self.motion
    }
    pub fn config(&self) -> &EpisodeConfig {
        &self.config
    }
    pub fn state(&self) -> &State {
        &self.state
    }
    pub fn sensors(&self) -> &Sensors {
        &self.sensors
    }
    /// The true (noise-free) outputs at the current instant.
    pub fn true_outputs(&self) -> &Outputs {
        &self.true_out
    }
    pub fn time(&self) -> f64 {
        self.substep as f64 * self.dt
    }
    pub fn step_index(&self) -> usize {
        self.step_index
    }
    pub fn n_steps(&self) -> usize {
        self.n_steps
    }
    pub fn is_done(&self) -> bool {
        self.done
    }
    pub fn history(&self) -> Option<&History> {
        self.history.as_ref()
    }

    /// Table acceleration at physics step `j` plus `frac` of a step.
    #[inline]
    fn ground(&self, j: u64, frac: f64) -> f64 {
        self.motion.at_sample((j as f64 + frac) * self.samples_per_step)
    }

    /// Advance one control period with the normalized `action` (clipped to [-1, 1]) times the force
    /// limit as the command, plus the in-loop controller. Errors on a non-finite action or a finished
    /// episode.
    pub fn step(&mut self, action: f64) -> Result<StepResult, String> {
        self.check_step(action)?;
        Ok(step_lanes::<1>([self], [action])[0])
    }

    /// Why `step(action)` would be refused, if it would.
    pub fn check_step(&self, action: f64) -> Result<(), String> {
        if !action.is_finite() {
            return Err(format!("action {action} is not a finite number"));
        }
        if self.done {
            return Err("step() called on a finished episode: reset first".into());
        }
        Ok(())
    }

    /// Whether this episode can share a lane group with `other` (same physics and control steps).
    pub fn lanes_compatible(&self, other: &Episode) -> bool {
        self.dt == other.dt && self.n_sub == other.n_sub
    }

    /// Samples at the start of physics step `j` (state before it, outputs from it) into the metrics
    /// and the cost; returns the cost sample.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)] // the samples of one substep
    fn sample(&mut self, j: u64, x: f64, v: f64, accel: f64, measured: f64, force: f64, saturated: bool) -> f64 {
        let a = &mut self.acc;
        a.peak_accel = a.peak_accel.max(accel.abs());
        a.peak_accel_measured = a.peak_accel_measured.max(measured.abs());
        if j >= self.tail_from {
            a.tail_sum_sq += accel * accel;
            a.n_tail += 1;
        }
        if (j as f64) < self.record_steps {
            a.sum_sq_accel += accel * accel;
            a.n_rms += 1;
        }
        a.peak_disp = a.peak_disp.max(x.abs());
        a.peak_vel = a.peak_vel.max(v.abs());
        a.peak_force = a.peak_force.max(force.abs());
        a.n_saturated += saturated as u64;
        a.n_samples += 1;
        if j >= self.residual_from {
            a.residual_sum += x;
            a.n_residual += 1;
        }
        let w = &self.config.reward;
        let an = accel / G;
        let xn = x / self.params.stroke_limit_m;
        // The control effort is the actuator's force beyond the ideal (undelayed) recentering spring: a
        // virtual spring's own force is not control, as in the paper's J(t) with a physical spring.
        let un = (force + self.model.virtual_stiffness * x) / self.params.weight_n;
        let high = if w.accel_high > 0.0 { w.accel_high * (an.abs() / w.accel_high_ref_g).powf(w.accel_high_power) } else { 0.0 };
        w.accel * an * an + w.disp * xn * xn + w.force * un * un + high
    }

    /// After the substeps: divergence and stroke checks, sensors, flags, history.
    fn finish_step(&mut self, before: State, acc_before: Accum, cost: f64) -> StepResult {
        let (w, stroke) = (self.config.reward, self.params.stroke_limit_m);
        self.step_index += 1;
        let ok = self.state.is_finite() && self.state.wen_y.abs() < 1.5 && self.state.rel_disp.abs() < 1.0e3 && cost.is_finite();
        let mut result = StepResult { reward: -cost / self.n_sub as f64, ..StepResult::default() };
        if !ok {
            // Keep the last good state so observations stay finite, and the metrics of the last good
            // step (the diverging substeps may have sampled infinities into the peaks).
            self.state = before;
            self.acc = acc_before;
            self.diverged = true;
            result.reward = 0.0;
        } else {
            self.read_sensors();
            let a = &mut self.acc;
            result.reward -= w.peak_accel * (a.peak_accel - a.paid_peak_accel) / G + w.peak_disp * (a.peak_disp - a.paid_peak_disp) / stroke + self.rate_cost;
            a.paid_peak_accel = a.peak_accel;
            a.paid_peak_disp = a.peak_disp;
        }
        if self.acc.peak_disp > stroke || self.state.rel_disp.abs() > stroke {
            self.stroke_exceeded = true;
        }
        let remaining = (self.n_steps - self.step_index) as f64;
        result.diverged = self.diverged;
        result.stroke_exceeded = self.stroke_exceeded;
        if self.diverged || (self.stroke_exceeded && self.config.stop_at_stroke) {
            result.terminated = true;
            result.reward -= w.termination_per_step * remaining;
            self.done = true;
        } else if self.step_index >= self.n_steps {
            result.truncated = true;
            self.done = true;
        }
        if let Some(h) = self.history.as_mut() {
            let s = &self.state;
            h.time.push(self.substep as f64 * self.dt);
            h.ground_accel.push(self.motion.at(self.substep as f64 * self.dt));
            h.abs_accel.push(self.true_out.abs_accel);
            h.abs_accel_measured.push(self.true_out.accel_measured);
            h.rel_disp.push(s.rel_disp);
            h.rel_vel.push(s.rel_vel);
            h.control_force.push(self.true_out.control_force);
            h.wen_y.push(s.wen_y);
        }
        result
    }

    /// Sensor reading at the current instant: the left limit, before a new command takes effect.
    /// The accelerometers read through their filter (when it is on).
    fn read_sensors(&mut self) {
        let ag = self.motion.at(self.substep as f64 * self.dt);
        let (gain, spring) = if self.n_delay == 0 { (self.gain, self.model.virtual_stiffness) } else { (0.0, 0.0) };
        let cmd = if self.substep == 0 { 0.0 } else { self.left_cmd };
        self.true_out = physics::outputs(&self.model, &self.state, ag, cmd, gain, spring);
        let filtered = self.model.filtered();
        let mut s = Sensors {
            abs_accel: self.true_out.accel_measured,
            rel_disp: self.state.rel_disp,
            rel_vel: self.state.rel_vel,
            ground_accel: if filtered { self.state.ground_measured } else { ag },
            control_force: self.true_out.control_force,
        };
        if let Some((na, nd, nv)) = self.noise {
            s.abs_accel += na.sample(&mut self.rng);
            s.rel_disp += nd.sample(&mut self.rng);
            s.rel_vel += nv.sample(&mut self.rng);
        }
        self.sensors = s;
    }

    /// The physical (true, unfiltered, noise-free) signals at the current instant, in [`SIGNALS`] order (SI).
    pub fn signals(&self) -> [f64; N_SIGNALS] {
        let (st, o) = (&self.state, &self.true_out);
        let ground = self.motion.at(self.time());
        [self.time(), o.abs_accel, st.rel_disp, st.rel_vel, ground, o.control_force, o.friction_force, st.wen_y]
    }

    /// Write the observation (see the gymnasium env's docstring for the table) into `out`.
    pub fn observe(&self, out: &mut [f32]) -> Result<(), String> {
        let c = &self.config.obs;
        if out.len() != c.size() {
            return Err(format!("observation buffer has {} entries, expected {}", out.len(), c.size()));
        }
        let s = &self.sensors;
        out[0] = (s.abs_accel / G) as f32;
        out[1] = (s.rel_disp / self.params.stroke_limit_m) as f32;
        out[2] = (s.rel_vel / c.vel_scale_m_s) as f32;
        out[3] = (s.ground_accel / G) as f32;
        out[4] = if self.model.force_limit > 0.0 { (s.control_force / self.model.force_limit) as f32 } else { 0.0 };
        out[5] = (self.equivalent_delay / c.delay_scale_s) as f32;
        for (o, hi) in out.iter_mut().zip(OBS_HIGH) {
            *o = o.clamp(-hi, hi);
        }
        for k in 0..c.n_pending {
            out[OBS_MEASURED + k] = self.actions.get(k) as f32;
        }
        Ok(())
    }

    /// Run to the end with zero external command (the in-loop controller acts alone).
    pub fn run_to_end(&mut self) -> Result<(), String> {
        while !self.done {
            self.step(0.0)?;
        }
        Ok(())
    }

    /// The episode summary so far.
    pub fn metrics(&self) -> EpisodeMetrics {
        let a = &self.acc;
        // Include the current instant (the end) in the peaks.
        let peak_accel = a.peak_accel.max(self.true_out.abs_accel.abs());
        let peak_force = a.peak_force.max(self.true_out.control_force.abs());
        let peak_disp = a.peak_disp.max(self.state.rel_disp.abs());
        let e = self.state.energy;
        let stored = self.state.stored_energy(&self.model);
        let imbalance = stored + e.friction + e.damping - e.input - e.control;
        let residual = if a.n_residual > 0 { a.residual_sum / a.n_residual as f64 } else { self.state.rel_disp };
        let peak_measured = a.peak_accel_measured.max(self.true_out.accel_measured.abs());
        EpisodeMetrics {
            peak_abs_accel: peak_accel,
            peak_abs_accel_measured: peak_measured,
            tail_rms_abs_accel: if a.n_tail > 0 { (a.tail_sum_sq / a.n_tail as f64).sqrt() } else { 0.0 },
            rms_abs_accel: if a.n_rms > 0 { (a.sum_sq_accel / a.n_rms as f64).sqrt() } else { 0.0 },
            peak_rel_disp: peak_disp,
            peak_rel_vel: a.peak_vel.max(self.state.rel_vel.abs()),
            residual_disp: residual,
            peak_force,
            peak_force_over_weight: peak_force / self.params.weight_n,
            saturated_fraction: if a.n_samples > 0 { a.n_saturated as f64 / a.n_samples as f64 } else { 0.0 },
            pga: self.motion.pga(),
            energy: e,
            energy_stored: stored,
            energy_balance_error: imbalance.abs() / e.input.abs().max(1e-12),
            duration: self.time(),
            delay: self.params.effective_delay_s(),
            equivalent_delay: self.equivalent_delay,
            stroke_exceeded: self.stroke_exceeded,
            diverged: self.diverged,
            steps: self.step_index,
        }
    }
}

/// Advance L episodes one control period together: their physics runs on `Lanes<L>` (vectorized
/// across episodes), everything per-episode (record, delay lines, metrics) per lane. Lane `i` computes
/// exactly what `eps[i].step(actions[i])` alone would. The caller guarantees every episode passes
/// `check_step` and all are `lanes_compatible`.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane i of every per-lane array
pub fn step_lanes<const L: usize>(mut eps: [&mut Episode; L], actions: [f64; L]) -> [StepResult; L] {
    let dt = eps[0].dt;
    let n_sub = eps[0].n_sub;
    let mut ext = [0.0; L];
    let mut before = [State::default(); L];
    let mut acc_before = [Accum::default(); L];
    let mut inst = [0.0; L];
    let mut inst_spring = [0.0; L];
    for i in 0..L {
        let e = &mut *eps[i];
        let a = actions[i].clamp(-1.0, 1.0);
        let jump = (a - e.action) * e.model.force_limit / e.params.weight_n;
        e.rate_cost = e.config.reward.command_rate * jump * jump;
        e.action = a;
        e.actions.push(a);
        ext[i] = a * e.model.force_limit;
        before[i] = e.state;
        acc_before[i] = e.acc;
        if e.n_delay == 0 {
            inst[i] = e.gain;
            inst_spring[i] = e.model.virtual_stiffness;
        }
    }
    let model = ModelLanes::gather(std::array::from_fn(|i| &eps[i].model));
    let mut st = StateLanes::gather(std::array::from_fn(|i| &eps[i].state));
    // The delayed law reads the measured acceleration at step boundaries. Filtered, it is a state,
    // known at the start of a step; unfiltered, it is z'' at the start of the step, which a delay of
    // one step needs before the step is taken (evaluated up front).
    let needs_now: [bool; L] = std::array::from_fn(|i| eps[i].gain > 0.0 && eps[i].n_delay == 1 && !eps[i].model.filtered());
    let any_now = needs_now.iter().any(|b| *b);
    let mut cost = [0.0; L];
    let mut d = DriveLanes::default();
    d.set_instant(&model, Lanes(inst), Lanes(inst_spring));
    // The end of one substep is the start of the next: (j + 1.0) and ((j + 1) + 0.0) are the same
    // float for j < 2^53, so the table acceleration there is reused bit for bit.
    let mut ag_start: [f64; L] = std::array::from_fn(|i| eps[i].ground(eps[i].substep, 0.0));
    for _ in 0..n_sub {
        let mut cmd0 = [0.0; L];
        let mut a0s = [0.0; L];
        let mut spring_terms = [[0.0; 3]; L];
        for i in 0..L {
            let e = &mut *eps[i];
            let j = e.substep;
            let n = e.n_delay;
            e.ext_line.push(ext[i]);
            let ext_d = e.ext_line.get(n);
            let ga = [ag_start[i], e.ground(j, 0.5), e.ground(j, 1.0)];
            ag_start[i] = ga[2];
            let mut cmd = [ext_d; 3];
            if n > 0 && e.gain > 0.0 {
                // u(t) = -gain a_m(t - tau): the measured z'' at boundaries j - n and j - n + 1, lerp'd.
                let (a0, a1) = if e.model.filtered() {
                    e.acc_line.push(st.af.0[i]);
                    (e.acc_line.get(n), Some(e.acc_line.get(n - 1)))
                } else {
                    (e.acc_line.get(n - 1), if n >= 2 { Some(e.acc_line.get(n - 2)) } else { None })
                };
                a0s[i] = a0;
                cmd0[i] = ext_d - e.gain * a0;
                if let Some(a1) = a1 {
                    cmd = [ext_d - e.gain * a0, ext_d - e.gain * 0.5 * (a0 + a1), ext_d - e.gain * a1];
                }
            }
            if n > 0 && e.model.virtual_stiffness > 0.0 {
                // The virtual spring -k x(t - tau), through the same delay.
                let k = e.model.virtual_stiffness;
                e.x_line.push(st.x.0[i]);
                let (x0, x1) = (e.x_line.get(n), e.x_line.get(n - 1));
                let terms = [k * x0, k * 0.5 * (x0 + x1), k * x1];
                cmd0[i] -= terms[0];
                for (c, t) in cmd.iter_mut().zip(terms) {
                    *c -= t;
                }
                spring_terms[i] = terms;
            }
            for k in 0..3 {
                d.ground_accel[k].0[i] = ga[k];
                d.command[k].0[i] = cmd[k];
            }
        }
        if any_now {
            // One step of delay: z''(t_j) is needed before this step, so evaluate it now.
            let mut d0 = DriveLanes::default();
            d0.set_instant(&model, Lanes::splat(0.0), Lanes::splat(0.0));
            let now = physics::outputs_lanes(&model, &st, d.ground_accel[0], Lanes(cmd0), &d0).abs_accel;
            for i in 0..L {
                if needs_now[i] {
                    let e = &mut *eps[i];
                    let ext_d = e.ext_line.get(e.n_delay);
                    let (a0, a1) = (a0s[i], now.0[i]);
                    e.acc_line.push(a1);
                    let c = [ext_d - e.gain * a0, ext_d - e.gain * 0.5 * (a0 + a1), ext_d - e.gain * a1];
                    for k in 0..3 {
                        d.command[k].0[i] = c[k] - spring_terms[i][k];
                    }
                }
            }
        }
        let (x, v) = (st.x, st.v);
        let out = physics::substep_lanes(&model, &mut st, &d, dt);
        for i in 0..L {
            let e = &mut *eps[i];
            if !needs_now[i] && !e.model.filtered() {
                e.acc_line.push(out.abs_accel.0[i]);
            }
            let j = e.substep;
            cost[i] += e.sample(j, x.0[i], v.0[i], out.abs_accel.0[i], out.accel_measured.0[i], out.control_force.0[i], out.saturated[i]);
            e.substep += 1;
        }
    }
    std::array::from_fn(|i| {
        let e = &mut *eps[i];
        e.state = st.lane(i);
        e.left_cmd = d.command[2].0[i];
        e.finish_step(before[i], acc_before[i], cost[i])
    })
}

/// Run a whole episode with an in-loop controller and no external command; never stops at the stroke.
pub fn simulate(params: &BridgeParams, motion: &GroundMotion, controller: Controller, seed: u64, record_history: bool) -> Result<(EpisodeMetrics, Option<History>), String> {
    let config = EpisodeConfig { stop_at_stroke: false, record_history, ..EpisodeConfig::default() };
    let mut ep = Episode::new(params.clone(), motion.clone(), controller, config, seed)?;
    ep.run_to_end()?;
    Ok((ep.metrics(), ep.history.take()))
}
