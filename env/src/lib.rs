//! isobridge-env: a sliding-isolated bridge with hybrid (active + passive) control, after
//! Nagarajaiah, Riley & Reinhorn (1993), "Control of sliding-isolated bridge with absolute acceleration
//! feedback", J. Eng. Mech. 119(11).
//!
//! Pure Rust, no Python. Modules, one job each:
//! - [`params`]: physical and numerical parameters (SI), defaults and validation;
//! - [`presets`]: the named actuators (`table`, `slow-loop`, `pure-delay`, `ideal`), parameter sets over them;
//! - [`model`]: the hot loop's data: constants derived from the parameters, the integrated state,
//!   the outputs;
//! - [`model_lanes`]: the same over L environments at once, and the drive of one substep;
//! - [`physics`]: the equations of motion and the one RK4 substep everything calls, written over
//!   [`lanes::Lanes`] so one env and a vector of four run the same code, bit for bit;
//! - [`lanes`]: L f64 values in lock-step (vectorizable), and the exp they share;
//! - [`batch`]: many episodes stepped in parallel (rayon), in lane groups;
//! - [`actuator`]: the actuator chain (transport delay line, servo loop, lag, limit, saturation), its
//!   frequency response and equivalent delay;
//! - [`controller`]: passive and the paper's absolute-acceleration law (eq. 14);
//! - [`ground`]: ground-motion records, their checks, scaling and shared views;
//! - [`records`]: the record files' readers (PEER AT2, CSV / text);
//! - [`synthetic`]: seeded Clough-Penzien motions (the paper's artificial motion);
//! - [`config`]: the episode's options (observation scaling, reward weights, ends, history);
//! - [`observation`]: the sensors' readings and their encoding as the observation;
//! - [`metrics`]: the accumulators, the episode summary and the time histories;
//! - [`reward`]: the instantaneous cost and the peak terms;
//! - [`episode`]: an episode = record + tail, its state between control periods, its sensors and summary;
//! - [`lockstep`]: the control period's loop, for one episode or lane groups of them in lock-step;
//! - [`group`]: one lane group through a control period's physics steps (drive, step, samples);
//! - [`retake`]: the exact map's retakes of the steps it cannot take whole, gathered across groups.

pub mod actuator;
pub mod batch;
pub mod config;
pub mod controller;
pub mod episode;
pub mod ground;
pub mod group;
pub mod lanes;
pub mod lockstep;
pub mod metrics;
pub mod model;
pub mod model_lanes;
pub mod observation;
pub mod params;
pub mod physics;
pub mod prefetch;
pub mod presets;
pub mod records;
pub mod retake;
pub mod reward;
pub mod synthetic;
pub mod units;
pub mod wen;

pub use batch::{Batch, StepBuffers};
pub use controller::{paper_gain_kg, Controller};
pub use episode::{simulate, Episode, EpisodeConfig, EpisodeMetrics, History, ObsConfig, RewardWeights, StepResult};
pub use ground::{GroundMotion, MotionError, MotionView};
pub use params::{BridgeParams, ParamError};
pub use synthetic::SyntheticSpec;
