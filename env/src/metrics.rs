//! What an episode reports: the running accumulators sampled at every physics step, the summary
//! metrics, and the optional time histories.

use serde::Serialize;

use crate::physics::Energy;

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

#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Accum {
    pub(crate) peak_accel: f64,
    pub(crate) peak_accel_measured: f64,
    pub(crate) tail_sum_sq: f64,
    pub(crate) n_tail: u64,
    pub(crate) sum_sq_accel: f64,
    pub(crate) n_rms: u64,
    pub(crate) peak_disp: f64,
    pub(crate) peak_vel: f64,
    pub(crate) peak_force: f64,
    pub(crate) n_saturated: u64,
    pub(crate) n_samples: u64,
    pub(crate) residual_sum: f64,
    pub(crate) n_residual: u64,
    /// The peaks already paid for by the peak terms of the reward.
    pub(crate) paid_peak_accel: f64,
    pub(crate) paid_peak_disp: f64,
}

/// Which physics steps count for the windowed metrics.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Windows {
    /// Physics steps of the record (the RMS window): steps before it count.
    pub(crate) record_steps: f64,
    /// First step of the residual-offset window (the last second).
    pub(crate) residual_from: u64,
    /// First step of the tail-RMS window (the last 5 s of the tail).
    pub(crate) tail_from: u64,
}

impl Accum {
    /// Sample physics step `j` (the state before it, the outputs at its start) into the accumulators.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)] // the samples of one substep
    pub(crate) fn sample(&mut self, w: &Windows, j: u64, x: f64, v: f64, accel: f64, measured: f64, force: f64, saturated: bool) {
        self.peak_accel = self.peak_accel.max(accel.abs());
        self.peak_accel_measured = self.peak_accel_measured.max(measured.abs());
        if j >= w.tail_from {
            self.tail_sum_sq += accel * accel;
            self.n_tail += 1;
        }
        if (j as f64) < w.record_steps {
            self.sum_sq_accel += accel * accel;
            self.n_rms += 1;
        }
        self.peak_disp = self.peak_disp.max(x.abs());
        self.peak_vel = self.peak_vel.max(v.abs());
        self.peak_force = self.peak_force.max(force.abs());
        self.n_saturated += saturated as u64;
        self.n_samples += 1;
        if j >= w.residual_from {
            self.residual_sum += x;
            self.n_residual += 1;
        }
    }
}
