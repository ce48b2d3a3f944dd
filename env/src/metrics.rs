//! What an episode reports: the running accumulators sampled at every physics step, the summary
//! metrics, and the optional time histories.

use serde::Serialize;

use crate::model::Energy;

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
    /// Peak |u| as the load cells record it (filtered; equal to `peak_force` without the filter), N.
    pub peak_force_measured: f64,
    /// Peak |u| / weight.
    pub peak_force_over_weight: f64,
    /// Fraction of physics steps in which the demanded force reached or exceeded the limit.
    pub saturated_fraction: f64,
    /// Peak |table acceleration| of the (scaled) record, m/s^2.
    pub pga: f64,
    /// Work terms at the end, J.
    pub energy: Energy,
    /// Kinetic + spring + gravity + the restraint's elastic energy at the end, J.
    pub energy_stored: f64,
    /// |stored + friction + damping + restraint - input - control| / (|input| + |control|): the
    /// imbalance over the energy the table and the actuator exchanged with the deck.
    pub energy_balance_error: f64,
    /// Simulated time, s.
    pub duration: f64,
    /// The transport delay actually simulated (rounded to the physics step), s.
    pub delay: f64,
    /// The equivalent delay of the actuator chain (phase slope over 0.5-5 Hz, with the control
    /// period's hold), s: see [`crate::actuator::equivalent_delay_s`].
    pub equivalent_delay: f64,
    /// |x| exceeded the stroke limit at some time (with a stop: the deck engaged its restraint).
    pub stroke_exceeded: bool,
    /// How many times the deck struck its displacement restraint (entered its contact from within
    /// the stroke), counted at the physics steps.
    pub stop_contacts: usize,
    /// The integration produced a non-finite or unbounded state; the run stopped there.
    pub diverged: bool,
    /// Control steps taken.
    pub steps: usize,
}

/// Running sums over the physics steps, each sample weighted by the fraction of a physics step it
/// stands for (1, or `1 / n` inside a step retaken as `n` substeps), so the RMS and the
/// fractions are time averages whatever the substeps. The counts are those weights' sums.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Accum {
    pub(crate) peak_accel: f64,
    pub(crate) peak_accel_measured: f64,
    pub(crate) tail_sum_sq: f64,
    pub(crate) n_tail: f64,
    pub(crate) sum_sq_accel: f64,
    pub(crate) n_rms: f64,
    pub(crate) peak_disp: f64,
    pub(crate) peak_vel: f64,
    pub(crate) peak_force: f64,
    pub(crate) peak_force_measured: f64,
    pub(crate) n_saturated: f64,
    pub(crate) n_samples: f64,
    pub(crate) residual_sum: f64,
    pub(crate) n_residual: f64,
    /// The share of a step the previous sample stood for (see [`Accum::sample`]; 1 before the first).
    pub(crate) last_share: f64,
    /// The acceleration just before a jump, for the half interval before the sample after it
    /// (see [`Accum::before_jump`]).
    pub(crate) left: f64,
    /// Peaks between samples, for steps too coarse to sample them (`wen_map = 1`); None: the
    /// sampled peaks (steps fine enough that the samples are the curve).
    pub(crate) between: Option<[Between; 2]>,
    /// The peaks already paid for by the peak terms of the reward.
    pub(crate) paid_peak_accel: f64,
    pub(crate) paid_peak_disp: f64,
    /// The stroke, m, and whether a restraint stands there (contacts are counted only then).
    pub(crate) stroke: f64,
    pub(crate) has_stop: bool,
    /// The last sample was in the restraint's contact; the contacts so far.
    pub(crate) in_contact: bool,
    pub(crate) stop_contacts: usize,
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

/// The peak of |a| between samples of a smooth signal: where the middle of three samples is the
/// largest in magnitude (all of one sign), the parabola through the three peaks at
/// `a1 - b^2 / (4 c)`, O(h^3) from the true peak where the sampled one is O(h^2) off (at 2 ms
/// steps, 0.1-0.2 % on the delayed law's 10-20 Hz content). Uneven spacing is allowed. Where the
/// force limit was reached at one of the three the signal has a kink there (its top is flat) and
/// a parabola would overshoot it: the samples stand. Where the signal jumps (a held command's
/// change arriving through a bare delay) the samples on either side are separate signals: a
/// parabola through a jump of size J overshoots by about J / 8 whatever the step (3.5 % of the
/// paper's law's peak, sampled as on the table, behind the pure delay), so the samples before it
/// end with the value just before the jump, and those after it start afresh.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Between {
    /// The last two samples, oldest first, the intervals after each (in steps), and whether the
    /// force was at its limit.
    a: [f64; 2],
    dt: [f64; 2],
    kink: [bool; 2],
    n: u8,
}

impl Between {
    /// Take the next sample `a` (whose interval after it is `dt`); returns the interpolated peak
    /// magnitude at the previous sample, or 0. `jump`: the signal jumps just before `a`, which
    /// starts a new signal.
    #[inline(always)]
    fn push(&mut self, a: f64, dt: f64, kink: bool, jump: bool) -> f64 {
        if jump {
            self.n = 0;
        }
        let [a0, a1] = self.a;
        let [h0, h1] = self.dt;
        let full = self.n >= 2 && !(kink | self.kink[0] | self.kink[1]);
        self.a = [a1, a];
        self.dt = [h1, dt];
        self.kink = [self.kink[1], kink];
        self.n = self.n.saturating_add(1);
        let local_peak = full && a1.abs() >= a0.abs() && a1.abs() >= a.abs() && a0 * a1 > 0.0 && a1 * a > 0.0;
        if !local_peak {
            return 0.0;
        }
        let (s0, s1) = ((a1 - a0) / h0, (a - a1) / h1);
        let c = (s1 - s0) / (h0 + h1);
        if c == 0.0 || c * a1 > 0.0 {
            return 0.0;
        }
        let b = s1 - c * h1;
        // The vertex lies within the two intervals where a1 is the sampled maximum of |a|.
        (a1 - b * b / (4.0 * c)).abs()
    }
}

impl Accum {
    /// Nothing sampled yet; `between`: interpolate the acceleration peaks between samples; contacts
    /// with a restraint (`has_stop`) beyond `stroke` counted.
    pub(crate) fn new(between: bool, stroke: f64, has_stop: bool) -> Accum {
        Accum { last_share: 1.0, between: between.then(Default::default), stroke, has_stop, ..Accum::default() }
    }

    /// The accelerations just before a jump (the left limits at the sample that follows, which
    /// says `jump`): the end of the signal before it, for the peaks, and for the sums' half
    /// interval before that sample (the trapezoid across a jump is first order in the step).
    #[inline(always)]
    pub(crate) fn before_jump(&mut self, accel: f64, measured: f64, saturated: bool) {
        self.left = accel;
        // The interval after it, to the sample after the jump, is not read: that one starts afresh.
        self.peaks(accel, measured, 0.0, saturated, false);
    }

    /// The acceleration peaks: the samples, and between samples where they are interpolated
    /// ([`Between::push`]'s `dt`, `kink` and `jump`).
    #[inline(always)]
    fn peaks(&mut self, accel: f64, measured: f64, dt: f64, kink: bool, jump: bool) {
        if let Some([ba, bm]) = self.between.as_mut() {
            self.peak_accel = self.peak_accel.max(ba.push(accel, dt, kink, jump));
            self.peak_accel_measured = self.peak_accel_measured.max(bm.push(measured, dt, kink, jump));
        }
        self.peak_accel = self.peak_accel.max(accel.abs());
        self.peak_accel_measured = self.peak_accel_measured.max(measured.abs());
    }

    /// Sample physics step `j` (the state before it, the outputs at its start) into the accumulators;
    /// `weight` is the share of the step that follows the sample (see [`Accum`]; the peaks take every
    /// sample); `jump`: the acceleration jumps just before this sample (its command does; see
    /// [`Accum::before_jump`]), so no peak is interpolated across it.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)] // the samples of one substep
    pub(crate) fn sample(&mut self, w: &Windows, j: u64, weight: f64, x: f64, v: f64, accel: f64, measured: f64, force: f64, force_measured: f64, saturated: bool, jump: bool) {
        // The sums are the trapezoidal rule: a sample stands for half the interval before it and
        // half the one after. On a uniform grid that is the plain sum (weight 1, bit for bit); where
        // some steps are split into substeps the left-point sum would be biased to first order by
        // where the splits fall (they follow the velocity reversals, not the clock).
        let share = weight;
        let last_share = self.last_share;
        let weight = 0.5 * (last_share + share);
        self.last_share = share;
        self.peaks(accel, measured, share, saturated, jump);
        // Across a jump the interval before the sample ends at the value just before it.
        let sq = if jump { 0.5 * (self.left * self.left * last_share + accel * accel * share) } else { accel * accel * weight };
        if j >= w.tail_from {
            self.tail_sum_sq += sq;
            self.n_tail += weight;
        }
        if (j as f64) < w.record_steps {
            self.sum_sq_accel += sq;
            self.n_rms += weight;
        }
        self.peak_disp = self.peak_disp.max(x.abs());
        let touching = self.has_stop & (x.abs() > self.stroke);
        self.stop_contacts += usize::from(touching & !self.in_contact);
        self.in_contact = touching;
        self.peak_vel = self.peak_vel.max(v.abs());
        self.peak_force = self.peak_force.max(force.abs());
        self.peak_force_measured = self.peak_force_measured.max(force_measured.abs());
        if saturated {
            self.n_saturated += weight;
        }
        self.n_samples += weight;
        if j >= w.residual_from {
            self.residual_sum += x * weight;
            self.n_residual += weight;
        }
    }
}
