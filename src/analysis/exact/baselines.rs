//! The baselines: an [`ExactEvaluator`] that skips one of its algorithms (its windows, the lower-bound
//! proofs, the corner solve, the sliding descent), for the tests that compare the
//! algorithm with what it must equal or improve on. Built with the `baselines` feature (and
//! in the crate's unit tests); without it [`Switches`] is empty and every switch reads on,
//! a constant the optimiser folds away.

#[cfg(any(test, feature = "baselines"))]
use super::ExactEvaluator;

/// Which of its algorithms an [`ExactEvaluator`](super::ExactEvaluator) runs: all of them by default.
#[cfg(any(test, feature = "baselines"))]
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Switches {
    no_windows: bool,
    no_proofs: bool,
    no_corner_solve: bool,
    no_slide: bool,
}

#[cfg(any(test, feature = "baselines"))]
impl Switches {
    /// Every algorithm on.
    pub(crate) fn all() -> Self {
        Self::default()
    }
    /// Calls go through the windows and the memo (else straight to the tree).
    pub(crate) fn windows(self) -> bool {
        !self.no_windows
    }
    /// The descents and rings skip the samples a proof of `lower_bounds` answers.
    pub(crate) fn proofs(self) -> bool {
        !self.no_proofs
    }
    /// A descent's last steps solve for the corner of G's pieces (`corner_solve`).
    pub(crate) fn corner_solve(self) -> bool {
        !self.no_corner_solve
    }
    /// A point-finger descent after an unconverged corner solve slides and hands a crawl
    /// over to the solve (`refine`'s `descend_or_solve`).
    pub(crate) fn slide(self) -> bool {
        !self.no_slide
    }
}

/// Which of its algorithms an [`ExactEvaluator`](super::ExactEvaluator) runs: all of them.
#[cfg(not(any(test, feature = "baselines")))]
#[derive(Clone, Copy, Debug)]
pub(crate) struct Switches;

#[cfg(not(any(test, feature = "baselines")))]
impl Switches {
    pub(crate) fn all() -> Self {
        Switches
    }
    #[inline(always)]
    pub(crate) fn windows(self) -> bool {
        true
    }
    #[inline(always)]
    pub(crate) fn proofs(self) -> bool {
        true
    }
    #[inline(always)]
    pub(crate) fn corner_solve(self) -> bool {
        true
    }
    #[inline(always)]
    pub(crate) fn slide(self) -> bool {
        true
    }
}

#[cfg(any(test, feature = "baselines"))]
impl ExactEvaluator<'_> {
    /// The same evaluator, with every descent halving its pattern's step down to the
    /// least step (no corner solve, `corner_solve`): the baseline the corner solve's minima are
    /// compared with.
    pub fn without_corner_solve(mut self) -> Self {
        self.switches.no_corner_solve = true;
        self
    }
    /// The same evaluator, with a point-finger descent after an unconverged corner solve
    /// keeping to its pattern search's first step and crawling on to its end (no slide, no
    /// hand-over to the solve): the baseline the travelling descent's ends are compared
    /// with.
    pub fn without_slide(mut self) -> Self {
        self.switches.no_slide = true;
        self
    }
    /// The same evaluator, with every descent and ring sampling all its points (no
    /// `lower_bounds` proofs): the baseline the proofs are tested against, which must give the
    /// same refinement bit for bit.
    pub fn without_proofs(mut self) -> Self {
        self.switches.no_proofs = true;
        self
    }
    /// The same evaluator answering every call from the tree (no windows, no memo): the
    /// baseline the windows are measured and tested against, which must give the same
    /// bits.
    pub fn without_windows(mut self) -> Self {
        self.switches.no_windows = true;
        self
    }
}
