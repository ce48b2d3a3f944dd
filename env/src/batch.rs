//! Many episodes stepped in one call, in parallel over all cores (rayon).
//!
//! Each row is an independent [`Episode`], the same type and the same substep function as the single
//! environment, so row `i` is bit-identical to a single episode built the same way, whatever the
//! number of rows or threads. Outputs are written into caller-owned, contiguous buffers (one row per
//! episode); stepping allocates nothing.

use rayon::prelude::*;

use crate::episode::{Episode, StepResult, N_SIGNALS};
use crate::lockstep::{step_groups, step_lanes};

/// Batches of at most this many rows are stepped on the calling thread (tunable by measurement:
/// `SEQUENTIAL_ROWS`; see experiments/benchmarks).
pub const SEQUENTIAL_ROWS: usize = 16;
const _: () = assert!(SEQUENTIAL_ROWS <= TASK_ROWS, "a sequential batch is one task");

/// Rows stepped together on `Lanes<LANES>` (4 f64 = one AVX2 register; 8 on AVX2 measured no faster).
pub const LANES: usize = 4;

/// Rows of one lane group where the processor has AVX-512 F, DQ and VL (8 f64 = one 512-bit register): a
/// lock-step chunk is `CHUNK_ROWS / WIDE_LANES` such groups (+21 % bridge-s/s at 1 ms, about +13 % at
/// 2 ms, measured; see experiments/benchmarks).
pub const WIDE_LANES: usize = 8;

/// Lane groups stepped in lock-step, so that the exact Wen map's retakes gather into full groups
/// across them (see [`step_groups`]; tunable by measurement, experiments/benchmarks).
pub const GROUPS: usize = 4;

/// Rows of one lock-step chunk: `GROUPS` groups of `LANES`.
pub const CHUNK_ROWS: usize = LANES * GROUPS;

/// Lanes the exact map's retakes of a lock-step chunk of `LANES`-wide groups run on (see
/// [`step_groups`]): one, each retaking lane alone, as on AVX-512 ([`WIDE_RETAKE_LANES`]). An
/// earlier form gathered them four at a time across the chunk's groups (+12 % bridge-s/s at 2 ms
/// against each group retaking on all its lanes). Lane by lane against four at a time (the
/// raw loop, N = 1024, distinct rows, one pinned thread, alternately, the same work): 2 ms 1.035x
/// (14 pairs, 14 wins, 1.02-1.09x), 1 ms 0.986x (9 pairs, 2 wins); callgrind counts 2 % more
/// instructions at 2 ms, so the gain is the idle lanes' time, not fewer instructions. At 2 ms a
/// step is retaken as 2, 3 or 4 substeps and lanes share a retake only at equal counts, so four-lane
/// retakes often ran with idle lanes; at 1 ms every retake is 2 substeps and they filled better. It
/// is also less code: the raw loop's release build took 350 s against 445 s (side by side).
pub const RETAKE_LANES: usize = 1;

/// Lanes the retakes of the AVX-512 groups (a chunk of [`WIDE_LANES`]-wide groups, or a task's one
/// group of [`TASK_LANES`]) run on: one, each retaking lane alone. Retakes cost about the same per
/// lane whatever their width. Against four at a time (the raw loop, N = 1024, distinct rows, one
/// pinned thread, alternately; measured on the chunks of eight-lane groups): 2 ms 0.99x (23 pairs,
/// 0.95-1.17x), 1 ms 1.01x (4 pairs, 4 wins); eight at a time (512-bit) 0.88x at 2 ms (4 pairs,
/// 0.86-0.89x). One lane is also the least code to compile (the raw loop's release build 310 s
/// against 631 s).
pub const WIDE_RETAKE_LANES: usize = 1;

/// Rows of one task (rayon's unit of work): two lock-step chunks, or, where the processor has
/// AVX-512, one lane group of [`TASK_LANES`] (before, one lock-step chunk of `TASK_ROWS /
/// WIDE_LANES` groups of [`WIDE_LANES`], which is what the next numbers compare). With distinct
/// rows (the exact map at 2 ms, PGA 0.2-0.8 g) a 16-row chunk had 2.4 lanes to retake per physics
/// step on average (none in 24 % of the steps, exactly one in 14 %), a 32-row chunk 4.7. Against
/// 16-row tasks, alternately (the raw loop, N = 1024, distinct rows at 0.2-0.6 g, retakes then four
/// at a time): +6 % bridge-s/s at 2 ms on one pinned thread (8 pairs, 7 wins, 0.97-1.10x), +3 % on
/// two threads (6 pairs, 5 wins), none at 1 ms (6 pairs, 0.98-1.03x).
pub const TASK_ROWS: usize = 2 * CHUNK_ROWS;

/// Lanes of the one lane group a whole task runs as where the processor has AVX-512: `TASK_ROWS`,
/// four 512-bit registers per quantity. Against four groups of [`WIDE_LANES`] in lock-step
/// (alternately; the raw loop, N = 1024, distinct rows): on one pinned thread
/// +11 % bridge-s/s at 1 ms (6 pairs, 5 wins, 0.90-1.18x) and +6 % at 2 ms (6 pairs, 6 wins,
/// 1.03-1.09x; a first set of 6 read 0.96x, 2 wins, 0.94-1.34x); on two threads +14 % at 1 ms
/// and +6 % at 2 ms (4 pairs each, all wins). An earlier set had read +2.5 % and +3 % (7 pairs each).
pub const TASK_LANES: usize = TASK_ROWS;

/// Step LANES compatible episodes together, with AVX2 code where the processor has it. The
/// arithmetic is the same IEEE operations either way (no FMA), so the results are too. Compiled
/// here once: a caller in another crate (the tests) that stepped a group through the generic
/// [`step_lanes`] would compile the whole lane-generic control step again.
pub fn step_group(eps: [&mut Episode; LANES], actions: [f64; LANES]) -> [StepResult; LANES] {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above).
            return unsafe { lane_kernels::group_avx2(eps, actions) };
        }
    }
    lane_kernels::group_portable(eps, actions)
}

/// Step `CHUNK_ROWS` compatible episodes in lock-step into `results` (one per row): as `GROUPS`
/// groups of `LANES` (AVX2 where present), or, where the processor has AVX-512, as
/// `CHUNK_ROWS / WIDE_LANES` groups of [`WIDE_LANES`] (one 512-bit register per quantity). Each lane
/// is the same IEEE operations whatever the width (no FMA), so the results are the same bits.
fn step_groups_chunk(eps: &mut [&mut Episode], actions: &[f64], results: &mut [StepResult]) {
    #[cfg(target_arch = "x86_64")]
    {
        if has_avx512() {
            // SAFETY: the processor supports AVX-512F, DQ and VL (checked just above).
            return results.copy_from_slice(unsafe { lane_kernels::chunk_avx512(eps, actions) }.as_flattened());
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above).
            return results.copy_from_slice(unsafe { lane_kernels::chunk_avx2(eps, actions) }.as_flattened());
        }
    }
    results.copy_from_slice(lane_kernels::chunk_portable(eps, actions).as_flattened());
}

/// The compiled lane-group kernels: each is the whole control step inlined at one width and
/// instruction set, so each is a large function. Each stands in a module of its own, which makes it
/// a codegen unit of its own: the compiler optimizes them in parallel (together in one unit they
/// took the library's build about 7 minutes of one core).
mod lane_kernels {
    use super::*;

    pub mod group_portable {
        use super::*;

        /// `LANES` rows as one group, portable code.
        #[inline(never)]
        pub fn kernel(eps: [&mut Episode; LANES], actions: [f64; LANES]) -> [StepResult; LANES] {
            step_lanes::<LANES>(eps, actions)
        }
    }
    pub use group_portable::kernel as group_portable;

    #[cfg(target_arch = "x86_64")]
    pub mod group_avx2 {
        use super::*;

        /// `LANES` rows as one group, AVX2 code.
        #[target_feature(enable = "avx2")]
        pub unsafe fn kernel(eps: [&mut Episode; LANES], actions: [f64; LANES]) -> [StepResult; LANES] {
            step_lanes::<LANES>(eps, actions)
        }
    }
    #[cfg(target_arch = "x86_64")]
    pub use group_avx2::kernel as group_avx2;

    pub mod chunk_portable {
        use super::*;

        /// `CHUNK_ROWS` rows as `GROUPS` groups of `LANES`, portable code.
        #[inline(never)]
        pub fn kernel(eps: &mut [&mut Episode], actions: &[f64]) -> [[StepResult; LANES]; GROUPS] {
            step_groups::<LANES, GROUPS, RETAKE_LANES>(eps, actions)
        }
    }
    pub use chunk_portable::kernel as chunk_portable;

    #[cfg(target_arch = "x86_64")]
    pub mod chunk_avx2 {
        use super::*;

        /// As [`super::chunk_portable`], AVX2 code.
        #[target_feature(enable = "avx2")]
        pub unsafe fn kernel(eps: &mut [&mut Episode], actions: &[f64]) -> [[StepResult; LANES]; GROUPS] {
            step_groups::<LANES, GROUPS, RETAKE_LANES>(eps, actions)
        }
    }
    #[cfg(target_arch = "x86_64")]
    pub use chunk_avx2::kernel as chunk_avx2;

    #[cfg(target_arch = "x86_64")]
    pub mod chunk_avx512 {
        use super::*;

        /// `CHUNK_ROWS` rows as groups of [`WIDE_LANES`], AVX-512 code.
        #[target_feature(enable = "avx512f,avx512dq,avx512vl")]
        pub unsafe fn kernel(eps: &mut [&mut Episode], actions: &[f64]) -> [[StepResult; WIDE_LANES]; CHUNK_ROWS / WIDE_LANES] {
            step_groups::<WIDE_LANES, { CHUNK_ROWS / WIDE_LANES }, WIDE_RETAKE_LANES>(eps, actions)
        }
    }
    #[cfg(target_arch = "x86_64")]
    pub use chunk_avx512::kernel as chunk_avx512;

    #[cfg(target_arch = "x86_64")]
    pub mod task_avx512 {
        use super::*;

        /// `TASK_ROWS` rows as one group of [`TASK_LANES`] into `results`, AVX-512 code.
        #[target_feature(enable = "avx512f,avx512dq,avx512vl")]
        pub unsafe fn kernel(eps: &mut [&mut Episode], actions: &[f64], results: &mut [StepResult]) {
            results.copy_from_slice(step_groups::<TASK_LANES, 1, WIDE_RETAKE_LANES>(eps, actions).as_flattened());
        }
    }
    #[cfg(target_arch = "x86_64")]
    pub use task_avx512::kernel as task_avx512;
}

/// Each lane-group kernel the batch chooses from, by itself, so that a test can hold every one this
/// processor runs to what each row computes alone (a kernel the processor lacks: `None`). They are
/// the batch's own compiled kernels: a test that instantiated `step_groups` at these widths itself
/// would compile the whole inlined step again per width, for minutes.
#[doc(hidden)]
pub mod kernels {
    use super::*;

    /// `CHUNK_ROWS` rows as `GROUPS` groups of `LANES`, portable code (the fallback).
    pub fn chunk_portable(eps: &mut [&mut Episode], actions: &[f64]) -> Vec<StepResult> {
        lane_kernels::chunk_portable(eps, actions).as_flattened().to_vec()
    }

    /// As [`chunk_portable`], in AVX2 code.
    pub fn chunk_avx2(eps: &mut [&mut Episode], actions: &[f64]) -> Option<Vec<StepResult>> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above).
            return Some(unsafe { lane_kernels::chunk_avx2(eps, actions) }.as_flattened().to_vec());
        }
        let _ = (eps, actions);
        None
    }

    /// `CHUNK_ROWS` rows as groups of [`WIDE_LANES`], in AVX-512 code.
    pub fn chunk_avx512(eps: &mut [&mut Episode], actions: &[f64]) -> Option<Vec<StepResult>> {
        #[cfg(target_arch = "x86_64")]
        if has_avx512() {
            // SAFETY: the processor supports AVX-512F, DQ and VL (checked just above).
            return Some(unsafe { lane_kernels::chunk_avx512(eps, actions) }.as_flattened().to_vec());
        }
        let _ = (eps, actions);
        None
    }

    /// `TASK_ROWS` rows as one group of [`TASK_LANES`], in AVX-512 code.
    pub fn task_avx512(eps: &mut [&mut Episode], actions: &[f64]) -> Option<Vec<StepResult>> {
        #[cfg(target_arch = "x86_64")]
        if has_avx512() {
            let mut results = vec![StepResult::default(); TASK_ROWS];
            // SAFETY: the processor supports AVX-512F, DQ and VL (checked just above).
            unsafe { lane_kernels::task_avx512(eps, actions, &mut results) };
            return Some(results);
        }
        let _ = (eps, actions);
        None
    }
}

/// Whether the processor has AVX-512 F, DQ and VL (the wide lane groups).
fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512dq") && std::arch::is_x86_feature_detected!("avx512vl")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Outputs of one batch step, one entry (or `obs_size`, or `N_SIGNALS`, entries) per row.
pub struct StepBuffers<'a> {
    pub obs: &'a mut [f32],
    /// Rows x [`N_SIGNALS`] physical signals after the step (SI).
    pub signals: &'a mut [f64],
    pub rewards: &'a mut [f64],
    pub terminated: &'a mut [bool],
    pub truncated: &'a mut [bool],
    pub diverged: &'a mut [bool],
    pub stroke_exceeded: &'a mut [bool],
}

/// `n` episode slots with a common observation size.
pub struct Batch {
    rows: Vec<Option<Episode>>,
    obs_size: usize,
}

impl Batch {
    pub fn new(n: usize, obs_size: usize) -> Batch {
        Batch { rows: (0..n).map(|_| None).collect(), obs_size }
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    pub fn obs_size(&self) -> usize {
        self.obs_size
    }

    /// Put a freshly reset episode in row `i`.
    pub fn set(&mut self, i: usize, ep: Episode) -> Result<(), String> {
        let n = self.rows.len();
        let slot = self.rows.get_mut(i).ok_or_else(|| format!("row {i} out of range 0..{n}"))?;
        let size = ep.config().obs.size();
        if size != self.obs_size {
            return Err(format!("row {i}: episode observation size {size} != batch observation size {}", self.obs_size));
        }
        *slot = Some(ep);
        Ok(())
    }

    pub fn get(&self, i: usize) -> Option<&Episode> {
        self.rows.get(i).and_then(|r| r.as_ref())
    }

    fn check_lengths(&self, what: &str, got: usize, per_row: usize) -> Result<(), String> {
        let want = self.rows.len() * per_row;
        if got != want {
            return Err(format!("{what} has {got} entries, expected {want}"));
        }
        Ok(())
    }

    /// Write every row's current observation into `obs` (rows x obs_size).
    pub fn observe(&self, obs: &mut [f32]) -> Result<(), String> {
        self.check_lengths("observation buffer", obs.len(), self.obs_size)?;
        for (i, (row, out)) in self.rows.iter().zip(obs.chunks_mut(self.obs_size)).enumerate() {
            row.as_ref().ok_or_else(|| format!("row {i} was never reset"))?.observe(out)?;
        }
        Ok(())
    }

    /// Step every row whose `skip` is false with its action, in parallel; skipped rows keep their
    /// observation (written anyway) and get reward 0 and no flags. All inputs are checked first, so
    /// on error nothing has moved.
    pub fn step(&mut self, actions: &[f64], skip: &[bool], out: StepBuffers<'_>) -> Result<(), String> {
        let n = self.rows.len();
        self.check_lengths("actions", actions.len(), 1)?;
        self.check_lengths("skip mask", skip.len(), 1)?;
        self.check_lengths("observation buffer", out.obs.len(), self.obs_size)?;
        self.check_lengths("signals buffer", out.signals.len(), N_SIGNALS)?;
        for (name, len) in [("rewards", out.rewards.len()), ("terminated", out.terminated.len()), ("truncated", out.truncated.len()), ("diverged", out.diverged.len()), ("stroke_exceeded", out.stroke_exceeded.len())] {
            self.check_lengths(name, len, 1)?;
        }
        for i in 0..n {
            let row = self.rows[i].as_ref().ok_or_else(|| format!("row {i} was never reset"))?;
            if !skip[i] {
                if !actions[i].is_finite() {
                    return Err(format!("action of row {i} ({}) is not a finite number", actions[i]));
                }
                if row.is_done() {
                    return Err(format!("row {i}: step() on a finished episode: reset it first"));
                }
            }
        }
        let d = self.obs_size;
        // Tasks of TASK_ROWS rows run as lane groups in lock-step (see `step_task`). Small batches run on the
        // calling thread: waking the worker threads costs more than they would save there.
        if n <= SEQUENTIAL_ROWS {
            // One task (SEQUENTIAL_ROWS <= TASK_ROWS).
            let StepBuffers { obs, signals: sig, rewards: rew, terminated: term, truncated: trunc, diverged: div, stroke_exceeded: stroke } = out;
            return step_task(&mut self.rows, ChunkOut { obs, sig, rew, term, trunc, div, stroke }, actions, skip, d);
        }
        self.rows
            .par_chunks_mut(TASK_ROWS)
            .zip(out.obs.par_chunks_mut(d * TASK_ROWS).zip(out.signals.par_chunks_mut(N_SIGNALS * TASK_ROWS)))
            .zip(out.rewards.par_chunks_mut(TASK_ROWS))
            .zip(out.terminated.par_chunks_mut(TASK_ROWS))
            .zip(out.truncated.par_chunks_mut(TASK_ROWS))
            .zip(out.diverged.par_chunks_mut(TASK_ROWS))
            .zip(out.stroke_exceeded.par_chunks_mut(TASK_ROWS))
            .zip(actions.par_chunks(TASK_ROWS).zip(skip.par_chunks(TASK_ROWS)))
            .try_for_each(|(((((((rows, (obs, sig)), rew), term), trunc), div), stroke), (acts, sk))| {
                step_task(rows, ChunkOut { obs, sig, rew, term, trunc, div, stroke }, acts, sk, d)
            })
    }
}

/// One task's output slices (up to TASK_ROWS rows).
struct ChunkOut<'a> {
    obs: &'a mut [f32],
    sig: &'a mut [f64],
    rew: &'a mut [f64],
    term: &'a mut [bool],
    trunc: &'a mut [bool],
    div: &'a mut [bool],
    stroke: &'a mut [bool],
}

/// Whether `rows` are all reset, unskipped and can share lanes with the first.
fn compatible(rows: &[Option<Episode>], sk: &[bool]) -> Result<bool, String> {
    let first = rows[0].as_ref().ok_or("row was never reset")?;
    Ok(!sk.iter().any(|s| *s) && rows.iter().all(|r| r.as_ref().is_some_and(|e| e.lanes_compatible(first))))
}

/// Step up to TASK_ROWS rows: as one lane group of [`TASK_LANES`] where the processor has AVX-512
/// and all are compatible and unskipped, else chunk by chunk ([`step_chunk`]); then their outputs.
/// Either way each row computes the same bits.
fn step_task(rows: &mut [Option<Episode>], out: ChunkOut<'_>, acts: &[f64], sk: &[bool], d: usize) -> Result<(), String> {
    let n = rows.len();
    let mut results = [StepResult::default(); TASK_ROWS];
    if n == TASK_ROWS && has_avx512() && compatible(rows, sk)? {
        let mut it = rows.iter_mut();
        let mut eps: [&mut Episode; TASK_ROWS] = std::array::from_fn(|_| it.next().and_then(|r| r.as_mut()).expect("checked above"));
        // SAFETY: the processor supports AVX-512F, DQ and VL (has_avx512, checked just above).
        #[cfg(target_arch = "x86_64")]
        unsafe {
            lane_kernels::task_avx512(&mut eps, acts, &mut results)
        };
        #[cfg(not(target_arch = "x86_64"))]
        unreachable!("has_avx512 is false off x86_64 ({} rows)", eps.len());
    } else {
        for ((rows, (acts, sk)), res) in rows.chunks_mut(CHUNK_ROWS).zip(acts.chunks(CHUNK_ROWS).zip(sk.chunks(CHUNK_ROWS))).zip(results.chunks_mut(CHUNK_ROWS)) {
            step_chunk(rows, acts, sk, res)?;
        }
    }
    for k in 0..n {
        let ep = rows[k].as_ref().ok_or("row was never reset")?;
        ep.observe(&mut out.obs[k * d..(k + 1) * d])?;
        out.sig[k * N_SIGNALS..(k + 1) * N_SIGNALS].copy_from_slice(&ep.signals());
        let r = &results[k];
        out.rew[k] = r.reward;
        out.term[k] = r.terminated;
        out.trunc[k] = r.truncated;
        out.div[k] = r.diverged;
        out.stroke[k] = r.stroke_exceeded;
    }
    Ok(())
}

/// Step up to CHUNK_ROWS rows into `results`: as GROUPS lane groups in lock-step when all CHUNK_ROWS are
/// compatible and unskipped; else by groups of LANES, together on vector lanes where LANES
/// compatible, unskipped rows are, else one lane per row. Either way each row computes the same bits.
fn step_chunk(rows: &mut [Option<Episode>], acts: &[f64], sk: &[bool], results: &mut [StepResult]) -> Result<(), String> {
    let n = rows.len();
    if n == CHUNK_ROWS && compatible(rows, sk)? {
        let mut it = rows.iter_mut();
        let mut eps: [&mut Episode; CHUNK_ROWS] = std::array::from_fn(|_| it.next().and_then(|r| r.as_mut()).expect("checked above"));
        step_groups_chunk(&mut eps, acts, results);
    } else {
        for (c, (rows, (acts, sk))) in rows.chunks_mut(LANES).zip(acts.chunks(LANES).zip(sk.chunks(LANES))).enumerate() {
            let res = &mut results[c * LANES..];
            if rows.len() == LANES && compatible(rows, sk)? {
                let mut it = rows.iter_mut();
                let eps: [&mut Episode; LANES] = std::array::from_fn(|_| it.next().and_then(|r| r.as_mut()).expect("checked above"));
                res[..LANES].copy_from_slice(&step_group(eps, std::array::from_fn(|k| acts[k])));
            } else {
                for k in 0..rows.len() {
                    if !sk[k] {
                        let ep = rows[k].as_mut().ok_or("row was never reset")?;
                        res[k] = ep.step(acts[k])?;
                    }
                }
            }
        }
    }
    Ok(())
}
