//! One episode: a ground motion plus a free-vibration tail, advanced one control period at a time.
//!
//! Data flow inside [`Episode::step`]:
//! `action (ZOH over control_dt)` [+ in-loop law on the measured acceleration, + virtual spring] ->
//! `delay line (physics-step resolution)` -> `physics::substep_lanes x n_sub` (servo loop, lag, limit,
//! deck, accelerometer filters) -> `metrics / cost samples` -> `sensors (+ noise)` -> `observation`.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::actuator::{equivalent_delay_s, DelayLine};
use crate::controller::Controller;
use crate::ground::{GroundMotion, MotionView};
use crate::params::BridgeParams;
use crate::physics::{self, Model, Outputs, State};
use crate::metrics::{Accum, Windows};
use crate::reward;
use crate::observation;

// The episode's vocabulary lives in its own modules; re-exported here, where it is used.
pub use crate::config::{EpisodeConfig, ObsConfig, RewardWeights};
pub use crate::metrics::{EpisodeMetrics, History};
pub use crate::observation::{Sensors, N_SIGNALS, OBS_FIELDS, OBS_HIGH, OBS_MEASURED, SIGNALS};

/// What one control step reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepResult {
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub diverged: bool,
    pub stroke_exceeded: bool,
}

/// A running episode. Built once per reset; stepping never allocates (unless recording history).
#[derive(Clone, Debug)]
pub struct Episode {
    pub(crate) params: BridgeParams,
    pub(crate) config: EpisodeConfig,
    pub(crate) model: Model,
    pub(crate) motion: MotionView,
    pub(crate) gain: f64,
    pub(crate) dt: f64,
    /// physics_dt / record dt: record samples per physics step.
    pub(crate) samples_per_step: f64,
    pub(crate) n_sub: usize,
    pub(crate) n_delay: usize,
    /// The delay's fraction of a step beyond `n_delay` ([`BridgeParams::delay_fraction`]).
    pub(crate) delay_frac: f64,
    pub(crate) n_steps: usize,
    /// Which physics steps the windowed metrics count.
    pub(crate) windows: Windows,
    /// The actuator chain's equivalent delay, s.
    pub(crate) equivalent_delay: f64,
    pub(crate) state: State,
    pub(crate) substep: u64,
    pub(crate) step_index: usize,
    pub(crate) action: f64,
    pub(crate) ext_line: DelayLine,
    /// The *measured* deck acceleration at physics-step boundaries (for the delayed in-loop law);
    /// under the exact map, unfiltered, each step's mean instead.
    pub(crate) acc_line: DelayLine,
    /// Under the exact map, unfiltered: the deck acceleration at each step's start (the delayed
    /// law's boundary values, beside the means in `acc_line`).
    pub(crate) acc_points: DelayLine,
    /// The relative displacement at physics-step boundaries (for the delayed virtual spring).
    pub(crate) x_line: DelayLine,
    pub(crate) actions: DelayLine,
    pub(crate) left_cmd: f64,
    /// The command-rate cost of the current step (see [`RewardWeights::command_rate`]).
    pub(crate) rate_cost: f64,
    pub(crate) sensors: Sensors,
    pub(crate) true_out: Outputs,
    pub(crate) acc: Accum,
    pub(crate) rng: ChaCha8Rng,
    pub(crate) noise: Option<(Normal<f64>, Normal<f64>, Normal<f64>)>,
    pub(crate) done: bool,
    pub(crate) diverged: bool,
    pub(crate) stroke_exceeded: bool,
    pub(crate) history: Option<History>,
}

impl Episode {
    /// Start an episode at rest on `motion` (a [`GroundMotion`], or a [`MotionView`] of a shared
    /// one). `seed` drives the sensor noise only.
    pub fn new(params: BridgeParams, motion: impl Into<MotionView>, controller: Controller, config: EpisodeConfig, seed: u64) -> Result<Episode, String> {
        params.validate().map_err(|e| e.to_string())?;
        controller.validate()?;
        config.validate()?;
        let motion = motion.into();
        motion.check().map_err(|e| e.to_string())?;
        let dt = params.physics_dt_s;
        let n_sub = params.substeps_per_control();
        let n_delay = params.delay_steps();
        let total = motion.duration() + params.tail_s;
        let n_steps = ((total / params.control_dt_s) - 1e-9).ceil().max(1.0) as usize;
        let total_sub = n_steps as u64 * n_sub as u64;
        if total_sub > MAX_EPISODE_SUBSTEPS {
            return Err(format!(
                "the episode would take {total_sub:.3e} physics steps (record {:.0} s + tail_s {} s at physics_dt_s = {} s): more than the {MAX_EPISODE_SUBSTEPS:.0e} limit (about four minutes of one core); use a shorter record or a coarser physics_dt_s",
                motion.duration(),
                params.tail_s,
                dt
            ));
        }
        if config.record_history && n_steps as u64 + 1 > MAX_HISTORY_STEPS {
            return Err(format!(
                "a history of {} control steps would need {:.1} GB (8 series of f64): at most {MAX_HISTORY_STEPS:.0e} steps; turn history off, or use a coarser control_dt_s or a shorter record",
                n_steps + 1,
                (n_steps as f64 + 1.0) * 64.0 / 1e9
            ));
        }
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
                // Grown as the episode runs beyond the first million steps: a long record must not
                // claim all its memory up front.
                v.reserve_exact((n_steps + 1).min(1 << 20));
            }
            h
        });
        let mut ep = Episode {
            model: Model::new(&params),
            gain: controller.gain_kg(),
            dt,
            samples_per_step: dt / motion.dt(),
            n_sub,
            n_delay,
            delay_frac: params.delay_fraction(),
            n_steps,
            windows: Windows { record_steps, residual_from: total_sub.saturating_sub(last_second), tail_from },
            equivalent_delay: equivalent_delay_s(&params),
            state: State::default(),
            substep: 0,
            step_index: 0,
            action: 0.0,
            // One push more for a fractional delay, read between two pushes.
            ext_line: DelayLine::new(n_delay + 1),
            acc_line: DelayLine::new(n_delay + 1),
            // Only the exact map's delayed law on the raw acceleration reads it.
            acc_points: DelayLine::new(if keeps_points(params.wen_map == 1.0, controller.gain_kg(), params.accel_filter_hz > 0.0) { n_delay + 1 } else { 0 }),
            x_line: DelayLine::new(n_delay + 1),
            actions: DelayLine::new(config.obs.n_pending),
            left_cmd: 0.0,
            rate_cost: 0.0,
            sensors: Sensors::default(),
            true_out: Outputs::default(),
            acc: Accum::new(params.wen_map == 1.0, params.stroke_limit_m, params.stop_stiffness_n_per_m > 0.0),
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
    pub fn motion(&self) -> &MotionView {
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

    /// Ask for what the coming control step reads first from outside the episode: the record at
    /// the current step and the delay lines (a hint; see [`crate::prefetch`]).
    #[inline(always)]
    pub(crate) fn prefetch(&self) {
        self.motion.prefetch_sample(self.substep as f64 * self.samples_per_step);
        self.ext_line.prefetch();
        self.actions.prefetch();
        if self.gain > 0.0 {
            self.acc_line.prefetch();
            self.acc_points.prefetch();
        }
        if self.model.virtual_stiffness > 0.0 {
            self.x_line.prefetch();
        }
    }

    /// Table acceleration at physics step `j` plus `frac` of a step.
    #[inline]
    pub(crate) fn ground(&self, j: u64, frac: f64) -> f64 {
        self.motion.at_sample((j as f64 + frac) * self.samples_per_step)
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

    /// Whether the delayed law's boundary values are kept in `acc_points` (see there).
    #[inline(always)]
    pub(crate) fn keeps_points(&self) -> bool {
        keeps_points(self.model.wen_map, self.gain, self.model.filtered())
    }

    /// Whether this episode can share a lane group with `other` (same physics and control steps).
    pub fn lanes_compatible(&self, other: &Episode) -> bool {
        self.dt == other.dt && self.n_sub == other.n_sub && self.model.wen_map == other.model.wen_map
    }

    /// Samples at the start of physics step `j` (state before it, outputs from it) into the metrics
    /// and the cost, with `weight` (see [`Accum`]); returns the (unweighted) cost sample.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)] // the samples of one substep
    pub(crate) fn sample(&mut self, j: u64, weight: f64, x: f64, v: f64, accel: f64, measured: f64, force: f64, force_measured: f64, saturated: bool, jump: bool) -> f64 {
        self.acc.sample(&self.windows, j, weight, x, v, accel, measured, force, force_measured, saturated, jump);
        // The control effort is the actuator's force beyond the ideal (undelayed) recentering spring.
        let effort = force + self.model.virtual_stiffness * x;
        reward::instant_cost(&self.config.reward, accel, x, effort, self.params.stroke_limit_m, self.params.weight_n)
    }

    /// After the substeps: divergence and stroke checks, sensors (from `now`, the outputs at the
    /// step's end under [`Episode::outputs_now`]'s table acceleration `ag` and command), flags,
    /// history.
    pub(crate) fn finish_step(&mut self, before: &State, acc_before: &Accum, cost: f64, now: Outputs, ag: f64) -> StepResult {
        let (w, stroke) = (self.config.reward, self.params.stroke_limit_m);
        self.step_index += 1;
        let ok = self.state.is_finite() && self.state.wen_y.abs() < 1.5 && self.state.rel_disp.abs() < 1.0e3 && cost.is_finite();
        let mut result = StepResult { reward: -cost / self.n_sub as f64, ..StepResult::default() };
        if !ok {
            // Keep the last good state so observations stay finite, and the metrics of the last good
            // step (the diverging substeps may have sampled infinities into the peaks).
            self.state = *before;
            self.acc = *acc_before;
            self.diverged = true;
            result.reward = 0.0;
        } else {
            self.read_sensors_from(now, ag);
            result.reward -= reward::pay_peak_rises(&w, &mut self.acc, stroke) + self.rate_cost;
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
    pub(crate) fn read_sensors(&mut self) {
        let (ag, cmd) = self.outputs_now();
        let (gain, spring) = self.instant_law();
        self.read_sensors_from(physics::outputs(&self.model, &self.state, ag, cmd, gain, spring), ag);
    }

    /// What the outputs at the current instant are evaluated with: the table acceleration and the
    /// command (the left limit: the last step's end, none before the first), under
    /// [`Episode::instant_law`].
    #[inline(always)]
    pub(crate) fn outputs_now(&self) -> (f64, f64) {
        let ag = self.motion.at(self.substep as f64 * self.dt);
        (ag, if self.substep == 0 { 0.0 } else { self.left_cmd })
    }

    /// The undelayed parts of the in-loop law: the acceleration gain (kg) and the virtual spring
    /// (N/m) with no delay, zero otherwise (they then act through the delay lines).
    #[inline(always)]
    pub(crate) fn instant_law(&self) -> (f64, f64) {
        if self.n_delay == 0 {
            (self.gain, self.model.virtual_stiffness)
        } else {
            (0.0, 0.0)
        }
    }

    /// [`Episode::read_sensors`] with the outputs `out` at the current instant already evaluated
    /// (under the table acceleration `ag`).
    #[inline(always)]
    pub(crate) fn read_sensors_from(&mut self, out: Outputs, ag: f64) {
        self.true_out = out;
        let filtered = self.model.filtered();
        let mut s = Sensors {
            abs_accel: self.true_out.accel_measured,
            rel_disp: self.state.rel_disp,
            rel_vel: self.state.rel_vel,
            ground_accel: if filtered { self.state.ground_measured } else { ag },
            control_force: self.true_out.force_measured,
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
        observation::encode(&self.sensors, self.params.stroke_limit_m, self.model.force_limit, self.equivalent_delay, &self.config.obs, &self.actions, out)
    }

    /// The metrics, and the history if one was recorded (the episode is consumed).
    pub fn into_results(mut self) -> (EpisodeMetrics, Option<History>) {
        (self.metrics(), self.history.take())
    }

    /// The episode summary so far.
    pub fn metrics(&self) -> EpisodeMetrics {
        let a = &self.acc;
        // Include the current instant (the end) in the peaks.
        let peak_accel = a.peak_accel.max(self.true_out.abs_accel.abs());
        let peak_force = a.peak_force.max(self.true_out.control_force.abs());
        let peak_force_measured = a.peak_force_measured.max(self.true_out.force_measured.abs());
        let peak_disp = a.peak_disp.max(self.state.rel_disp.abs());
        let e = self.state.energy;
        let stored = self.state.stored_energy(&self.model);
        let imbalance = stored + e.friction + e.damping + e.restraint - e.input - e.control;
        let residual = if a.n_residual > 0.0 { a.residual_sum / a.n_residual } else { self.state.rel_disp };
        let peak_measured = a.peak_accel_measured.max(self.true_out.accel_measured.abs());
        EpisodeMetrics {
            peak_abs_accel: peak_accel,
            peak_abs_accel_measured: peak_measured,
            tail_rms_abs_accel: if a.n_tail > 0.0 { (a.tail_sum_sq / a.n_tail).sqrt() } else { 0.0 },
            rms_abs_accel: if a.n_rms > 0.0 { (a.sum_sq_accel / a.n_rms).sqrt() } else { 0.0 },
            peak_rel_disp: peak_disp,
            peak_rel_vel: a.peak_vel.max(self.state.rel_vel.abs()),
            residual_disp: residual,
            peak_force,
            peak_force_measured,
            peak_force_over_weight: peak_force / self.params.weight_n,
            saturated_fraction: if a.n_samples > 0.0 { a.n_saturated / a.n_samples } else { 0.0 },
            pga: self.motion.pga(),
            energy: e,
            energy_stored: stored,
            energy_balance_error: imbalance.abs() / (e.input.abs() + e.control.abs()).max(1e-12),
            duration: self.time(),
            delay: self.params.effective_delay_s(),
            equivalent_delay: self.equivalent_delay,
            stroke_exceeded: self.stroke_exceeded,
            stop_contacts: a.stop_contacts + usize::from(self.model.stop_penetration(self.state.rel_disp) != 0.0 && !a.in_contact),
            diverged: self.diverged,
            steps: self.step_index,
        }
    }
}

/// Whether an episode keeps the delayed law's boundary values beside its step means: the exact map's
/// delayed law (`gain`, kg) on the raw acceleration (a filtered one is a state, sampled at the
/// boundaries itself).
fn keeps_points(wen_map: bool, gain: f64, filtered: bool) -> bool {
    wen_map && gain > 0.0 && !filtered
}

/// Run a whole episode with an in-loop controller and no external command, to its end.
pub fn simulate(params: &BridgeParams, motion: &GroundMotion, controller: Controller, seed: u64, record_history: bool) -> Result<(EpisodeMetrics, Option<History>), String> {
    let mut ep = simulation(params, motion, controller, seed, record_history)?;
    ep.run_to_end()?;
    Ok(ep.into_results())
}

/// The episode [`simulate`] runs, not yet stepped (to run it in chunks with [`Episode::run_for`]).
pub fn simulation(params: &BridgeParams, motion: &GroundMotion, controller: Controller, seed: u64, record_history: bool) -> Result<Episode, String> {
    let config = EpisodeConfig { stop_at_stroke: false, record_history, ..EpisodeConfig::default() };
    Episode::new(params.clone(), motion.clone(), controller, config, seed)
}

/// The most physics substeps one episode may take: about four minutes of one core (8e6 substeps/s
/// measured); a day-long record at the default 0.1 ms step (8.6e8) fits.
pub const MAX_EPISODE_SUBSTEPS: u64 = 2_000_000_000;
/// The most control steps a recorded history may hold (8 series of f64: 1.3 GB).
pub const MAX_HISTORY_STEPS: u64 = 20_000_000;
