//! When a run may end before the horizon: once everything the study reports is known
//! ([`Needs`]; docs/model.md §2 "Ending when the outputs are known").
//!
//! A history is computed increment by increment and nothing after an increment changes the rows
//! before it, so every quantity read from rows 0 … k is final once row k exists. The lives a
//! study reports are the *earlier* of the rut and fatigue crossings ([`CriterionPasses::first`]):
//! once one mode has crossed at N < passes(k), a later crossing of the other mode lies beyond
//! passes(k) > N and cannot change the earlier one or its mode. (A crossing exactly at passes(k)
//! could tie with a crossing of the next increment rounded down to passes(k), and the tie goes to
//! rut; such a run goes one increment further.) A value at a pass count n ([`crate::history::value_at`])
//! reads the two rows around n, so it is final once a row reaches n. The run therefore ends
//! after the first increment at which all its needs hold, and its lives, PLRF (Eq 18), SE
//! (Eq 19) and values at pass counts are bit-identical to those of the run to the horizon.
//!
//! The same test decides how far a horizon extended on demand
//! ([`super::Traffic::max_horizon_passes`]) runs on: after the increment that reaches the
//! horizon, a run whose needs are not met goes on until they are, the model-validity stop fires
//! or the extended horizon is reached. A run to the horizon (`output.curves = "to-horizon"`)
//! reads its needs only there ([`Needs::before_horizon`] false); without needs it runs on for its
//! own lives.

use crate::history::{CriterionPasses, Lives};

/// What a run must determine before it may end early.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Needs {
    /// The critical life (earlier of the rut and fatigue crossings) must be known.
    pub critical: bool,
    /// The failure life (earlier of the two) and its mode must be known.
    pub failure: bool,
    /// The history must reach this many passes: the largest pass count a value is read at
    /// (sensitivity `at_passes`, the reference case's failure life for SE). Snapshots are
    /// always awaited.
    pub passes: f64,
    /// Whether the run may end before the horizon once the needs are met (`output.curves =
    /// "to-outputs"`); `false`: it runs to the horizon and the needs only decide how far an
    /// extended horizon goes past it.
    pub before_horizon: bool,
}

impl Needs {
    /// The needs of a study's realization: both lives, and a history reaching `passes`.
    pub fn lives_and(passes: f64) -> Needs {
        Needs { critical: true, failure: true, passes, before_horizon: true }
    }

    /// The needs of a run to the horizon whose extension ([`super::Traffic::max_horizon_passes`])
    /// goes on for both lives and a history reaching `passes`.
    pub fn past_horizon(passes: f64) -> Needs {
        Needs { before_horizon: false, ..Needs::lives_and(passes) }
    }

    /// Whether the lives `lives` of a history whose last row is at `passes_done` satisfy the
    /// needs (snapshots are checked by the caller).
    pub(super) fn met(&self, lives: &Lives, passes_done: f64) -> bool {
        let known = |c: &CriterionPasses| c.first().is_some_and(|(n, _)| n < passes_done);
        (!self.critical || known(&lives.critical))
            && (!self.failure || known(&lives.failure))
            && passes_done >= self.passes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lives(critical: (Option<f64>, Option<f64>), failure: (Option<f64>, Option<f64>)) -> Lives {
        Lives {
            critical: CriterionPasses { rut: critical.0, fatigue: critical.1 },
            failure: CriterionPasses { rut: failure.0, fatigue: failure.1 },
        }
    }

    #[test]
    fn needs_are_met_only_once_every_life_and_pass_count_is_final() {
        let n = Needs::lives_and(5e5);
        let both = lives((Some(1e5), None), (None, Some(3e5)));
        assert!(n.met(&both, 6e5));
        // The pass count is not reached yet.
        assert!(!n.met(&both, 4.9e5));
        // A failure crossing exactly at the last row may still tie with the other mode.
        assert!(!Needs::lives_and(0.0).met(&lives((Some(1e5), None), (Some(6e5), None)), 6e5));
        // No failure yet.
        assert!(!n.met(&lives((Some(1e5), None), (None, None)), 6e5));
        // Only the critical life needed.
        assert!(Needs { critical: true, failure: false, passes: 0.0, before_horizon: true }
            .met(&lives((None, Some(2.0)), (None, None)), 3.0));
        // Nothing needed: met at once.
        assert!(Needs::default().met(&Lives::default(), 1.0));
    }
}
