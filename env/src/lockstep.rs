//! Stepping episodes: one control period of L episodes at once on `Lanes<L>` ([`step_lanes`]), of
//! G such groups in lock-step with the exact Wen map's retakes gathered across them
//! ([`step_groups`]), and the single episode's step, which is the same code at L = 1.

use std::mem::MaybeUninit;

use crate::episode::{Episode, StepResult};
use crate::group::Group;
use crate::retake::retake_near;

impl Episode {
    /// Advance one control period with the normalized `action` (clipped to [-1, 1]) times the force
    /// limit as the command, plus the in-loop controller. Errors on a non-finite action or a finished
    /// episode.
    pub fn step(&mut self, action: f64) -> Result<StepResult, String> {
        self.check_step(action)?;
        Ok(step_lanes::<1>([self], [action])[0])
    }

    /// Run to the end with zero external command (the in-loop controller acts alone).
    pub fn run_to_end(&mut self) -> Result<(), String> {
        while !self.done {
            self.step(0.0)?;
        }
        Ok(())
    }

    /// Step with zero actions until done or until about `budget` physics substeps have run (whole
    /// control steps); true when done. Lets a caller run a long episode in chunks and check for an
    /// interrupt between them.
    pub fn run_for(&mut self, budget: u64) -> Result<bool, String> {
        let mut used = 0u64;
        while !self.done && used < budget {
            self.step(0.0)?;
            used += self.n_sub as u64;
        }
        Ok(self.done)
    }
}

/// Advance L episodes one control period together: their physics runs on `Lanes<L>` (vectorized
/// across episodes), everything per-episode (record, delay lines, metrics) per lane. Lane `i` computes
/// exactly what `eps[i].step(actions[i])` alone would. The caller guarantees every episode passes
/// `check_step` and all are `lanes_compatible`.
#[inline(always)]
pub fn step_lanes<const L: usize>(mut eps: [&mut Episode; L], actions: [f64; L]) -> [StepResult; L] {
    let [r] = step_groups::<L, 1, L>(&mut eps, &actions);
    r
}

/// Advance `G` groups of `L` episodes (`eps[g * L + i]` is lane `i` of group `g`) one control period
/// in lock-step: each group's physics on `Lanes<L>` as [`step_lanes`] does, and the exact map's
/// retakes (the steps that reversed or crossed the notch, `retake`) gathered across the groups
/// into groups of `R` lanes, so that a lane retaking alone does not cost a whole group's
/// substeps. Every lane computes exactly what its episode would alone (the lanes of a computation
/// never mix), whichever lanes it shares a retake with. The caller guarantees `eps.len() == L * G`,
/// that every episode passes `check_step` and that all are `lanes_compatible`.
#[inline(always)]
pub fn step_groups<const L: usize, const G: usize, const R: usize>(eps: &mut [&mut Episode], actions: &[f64]) -> [[StepResult; L]; G] {
    assert!(eps.len() == L * G && actions.len() == L * G, "step_groups: {} episodes and {} actions for {G} groups of {L}", eps.len(), actions.len());
    let dt = eps[0].dt;
    let n_sub = eps[0].n_sub;
    let wen_map = eps[0].model.wen_map;
    if L * G > 1 {
        // Every row's record and delay lines asked for at once, so that their cache misses overlap.
        for e in eps.iter() {
            e.prefetch();
        }
    }
    // Each group built in its slot: `std::array::from_fn` built each one apart and then moved it and
    // the whole array (about 3.4 KB a group; two `memcpy` per chunk and control step, 5 % of the raw
    // loop's time at 2 ms, sampled by `perf`).
    let mut slots: [MaybeUninit<Group<L>>; G] = [const { MaybeUninit::uninit() }; G];
    for (g, slot) in slots.iter_mut().enumerate() {
        slot.write(Group::begin(&mut eps[g * L..(g + 1) * L], &actions[g * L..(g + 1) * L]));
    }
    // SAFETY: every slot was written just above, and `[MaybeUninit<T>; G]` has the layout of
    // `[T; G]`; `Group` has no drop glue, so nothing is leaked when `slots` goes out of scope.
    let groups: &mut [Group<L>; G] = unsafe { &mut *slots.as_mut_ptr().cast::<[Group<L>; G]>() };
    for _ in 0..n_sub {
        for (g, group) in groups.iter_mut().enumerate() {
            let rows = &mut eps[g * L..(g + 1) * L];
            group.drive(rows);
            group.take_step(rows, wen_map, dt);
        }
        if wen_map {
            retake_near::<L, G, R>(eps, groups, dt);
        }
        for (g, group) in groups.iter_mut().enumerate() {
            group.end_substep(&mut eps[g * L..(g + 1) * L], wen_map);
        }
    }
    std::array::from_fn(|g| groups[g].finish(&mut eps[g * L..(g + 1) * L]))
}
