//! The rigid-body squeezes of one part in one gripper ([`RigidSqueezer`]): each runs the engine's
//! [`World`] in segments, checks its end against the exact geometry ([`end_state`]),
//! decides whether a stop is a rest ([`rest_check`]) and shakes the part on where it is
//! not; the static check holds the part fixed and closes the plates on it.

use super::engine::{Ending, EngineOptions, Frame, PartShape, RawEnd, RigidSqueezeEnd, World};
use super::{end_state, rest_check};
use crate::analysis::exact::ExactEvaluator;
use crate::analysis::refine;
use crate::model::{Gripper, Part};

/// The squeezes of one part in one gripper: the part's collision shape built once, and
/// the geometry the engine simulates (point fingers as balls of `point_radius` D), whose
/// exact G checks every end.
pub struct RigidSqueezer<'a> {
    part: &'a Part,
    gripper: &'a Gripper,
    shape: PartShape,
    /// The simulated gripper: the real one, or for point fingers discs of the tip balls'
    /// radius.
    simulated: Gripper,
    /// The persistence tolerance (part units): how far G may rise on the way to a lower
    /// pose ([`rest_check`]).
    persistence: f64,
    /// The larger of the persistence tolerance and `rest_drop` D: a stop from which a
    /// lower pose than this below it is reachable is no rest.
    drop: f64,
    opts: EngineOptions,
}

/// The step budget is run in this many segments: a squeeze still creeping at the end of
/// one is shaken down the exact G's descent (a shake like a rest check's).
const SEGMENTS: usize = 4;

/// The most shakes one squeeze gets before it is given up as `step_cap`.
const MAX_SHAKES: usize = 4;

impl<'a> RigidSqueezer<'a> {
    /// `persistence`: the report's persistence tolerance (part units).
    pub fn new(
        part: &'a Part,
        gripper: &'a Gripper,
        persistence: f64,
        opts: &EngineOptions,
    ) -> RigidSqueezer<'a> {
        let simulated = simulated_gripper(part, gripper, opts);
        RigidSqueezer {
            part,
            gripper,
            shape: PartShape::new(part),
            simulated,
            persistence,
            drop: persistence.max(opts.rest_drop * part.diameter()),
            opts: *opts,
        }
    }

    /// Squeezes the part from (x, theta), recording a frame every `record` steps.
    pub fn squeeze(&self, x: f64, theta: f64, record: usize) -> RigidSqueezeEnd {
        let d = self.part.diameter();
        let ex = ExactEvaluator::new(self.part, &self.simulated);
        let fault = self.opts.fault_threshold * d;
        let mut frames = Vec::new();
        let (mut steps, mut shakes) = (0, 0);
        let mut start = (x, theta);
        // The plates' level at the last shake on the real gripper's G.
        let mut real_shaken: Option<f64> = None;
        loop {
            let mut w = World::new(
                self.part,
                &self.shape,
                self.gripper,
                start.0,
                start.1,
                false,
                &self.opts,
            );
            let (raw, creep) =
                self.run_segments(&ex, &mut w, record, &mut steps, shakes, &mut frames);
            if let Some(down) = creep {
                shakes += 1;
                start = ex.to_pose(down);
                continue;
            }
            let pose = w.part_pose();
            let (upper, lower) = w.tip_lines();
            let penetration = self.penetration(&w);
            let held = raw.at_rest && !raw.escaped;
            let u = ex.from_pose(pose[0], pose[2]);
            // G of the pegs as the soft contacts left them (`plates_against_g`).
            let shrunk = self.shrunk_gripper(penetration);
            let inner = shrunk.as_ref().map(|g| ExactEvaluator::new(self.part, g));
            let effective = inner.as_ref().unwrap_or(&ex);
            let plate_minus_g = if held {
                let reach = fault + 2.0 * penetration;
                let exacts: Vec<&ExactEvaluator> =
                    std::iter::once(&ex).chain(inner.as_ref()).collect();
                end_state::plates_against_g(&exacts, u, upper - lower, reach)
            } else {
                0.0
            };
            // NaN: G is infinite all about the end pose while the plates hold the part.
            let faulty = penetration > fault || !(plate_minus_g.abs() <= fault);
            let mut ending = if faulty {
                Ending::EngineFault
            } else if raw.escaped {
                Ending::Escaped
            } else if !raw.at_rest {
                Ending::StepCap
            } else if shakes > 0 {
                Ending::Shaken
            } else {
                Ending::Rest
            };
            if matches!(ending, Ending::Rest | Ending::Shaken) {
                // The level the plates stand at, not G at the pose itself: at a cliff's
                // edge (a vertex on a finger line) G there may be the cliff's top.
                let g_here = upper - lower;
                if let Some(down) =
                    rest_check::lower_pose(effective, u, g_here, self.persistence, self.drop)
                        .or_else(|| {
                            // Only while it gets the pegs lower (the method's doc).
                            if real_shaken.is_some_and(|l| g_here >= l - self.drop) {
                                return None;
                            }
                            real_shaken = Some(g_here);
                            self.lower_pose_of_real_gripper(u)
                        })
                {
                    if shakes < MAX_SHAKES && steps < self.opts.max_steps {
                        shakes += 1;
                        start = ex.to_pose(down);
                        continue;
                    }
                    ending = Ending::StepCap;
                }
            }
            return RigidSqueezeEnd {
                x: pose[0],
                y: pose[1],
                theta: pose[2],
                g: w.plate_distance(),
                escaped: raw.escaped,
                at_rest: matches!(ending, Ending::Rest | Ending::Shaken),
                ending,
                shakes,
                penetration,
                plate_minus_g,
                contacts: raw.contacts,
                steps,
                frames,
            };
        }
    }

    /// The simulated gripper with its pegs shrunk by `penetration`, the geometry the engine
    /// realised at rest; None without penetration. A soft contact at rest has its peg
    /// pressed `penetration` into the part: what the engine realised is a peg between the
    /// simulated radius r and r - penetration (which does not penetrate at all), and the
    /// plates are checked against G of both ([`end_state::plates_against_g`]). Their
    /// difference is what a steep wall or a gap narrower than the peg makes of a
    /// penetration within the threshold: a peg pressed 3e-5 D into a wall 6 degrees off
    /// the plates' motion stands 3e-4 D lower than G of the full radius. The rest check
    /// searches the shrunk geometry too: a peg pressed into a slot narrower than itself
    /// (a spider's leg) is blocked there for the full radius, not for the engine.
    fn shrunk_gripper(&self, penetration: f64) -> Option<Gripper> {
        if !(penetration > 0.0) {
            return None;
        }
        let r = self.simulated.finger_radius();
        Gripper::new(
            self.simulated.fingers(),
            (r - penetration).max(0.0),
            self.simulated.stroke(),
        )
        .ok()
    }

    /// The rest check on the analysed gripper's own G, where the engine simulates point
    /// fingers as pegs: a dip that point fingers leave with a rise within the persistence
    /// tolerance, and so the analysis merges into its basin, can be deeper for the pegs
    /// (a slot narrower than a peg: a spider's leg, 4e-5 D for points, 1-3e-4 D for
    /// pegs 1e-4 D wide). The part is shaken out of it as out of any such dip; the level
    /// is the point fingers' G at the pose, not the plates' (pegs stand higher in a notch
    /// narrower than they are, and that is no lower pose). The bottom of a notch narrower
    /// than a peg is lower only for points, and a shake there puts the pegs back where
    /// they stood: the caller shakes the part so only while each rest is lower than the
    /// one before by more than the drop threshold.
    fn lower_pose_of_real_gripper(&self, u: [f64; 2]) -> Option<[f64; 2]> {
        if self.simulated == *self.gripper {
            return None;
        }
        let real = ExactEvaluator::new(self.part, self.gripper);
        rest_check::lower_pose(&real, u, real.g(u), self.persistence, self.drop)
    }

    /// Runs `w` in segments of a [`SEGMENTS`]th of the step budget until it stops, the
    /// part escapes or the budget is spent. A part still creeping after a segment (down a
    /// floor sloping less than the engine's damping lets it cross in the budget) is
    /// shaken: where the exact G's descent from its pose (G only falls on it) gets lower
    /// by more than `rest_motion` D, that end is returned with the run so far, to be
    /// squeezed again from; otherwise the same world runs on.
    fn run_segments(
        &self,
        ex: &ExactEvaluator,
        w: &mut World,
        record: usize,
        steps: &mut usize,
        shakes: usize,
        frames: &mut Vec<Frame>,
    ) -> (RawEnd, Option<[f64; 2]>) {
        let max = self.opts.max_steps;
        loop {
            let budget = (max - *steps).min(max / SEGMENTS);
            let raw = w.run(record, budget, frames);
            *steps += raw.steps;
            if raw.at_rest || raw.escaped || *steps >= max {
                return (raw, None);
            }
            if shakes < MAX_SHAKES {
                let pose = w.part_pose();
                let u = ex.from_pose(pose[0], pose[2]);
                let (down, g_down, _) = refine::descend(ex, u, 1e-3 * ex.rho, 1e-9 * ex.rho);
                if g_down < ex.g(u) - self.opts.rest_motion * self.part.diameter() {
                    return (raw, Some(down));
                }
            }
        }
    }

    /// The deepest any peg of the simulated geometry lies in the part, where `w` left
    /// them (shafts 2 D long: beyond anything the part reaches).
    fn penetration(&self, w: &World) -> f64 {
        let (upper, lower) = w.tip_lines();
        let radius = self.simulated.finger_radius();
        let d = self.part.diameter();
        let pegs = end_state::pegs(&self.simulated, radius, upper, lower, 2.0 * d);
        end_state::max_penetration(self.part.vertices(), w.part_pose(), &pegs)
    }

    /// The static check: the part held fixed at (x, theta), the plates closed on it.
    /// Returns the end (its `g` is the plate distance at rest) and the plates' largest
    /// drift off their line x = 0 (the prismatic joints' residual), in the part's units.
    pub fn static_check(&self, x: f64, theta: f64) -> (RigidSqueezeEnd, f64) {
        let mut w = World::new(
            self.part,
            &self.shape,
            self.gripper,
            x,
            theta,
            true,
            &self.opts,
        );
        let mut frames = Vec::new();
        let raw = w.run(0, self.opts.max_steps, &mut frames);
        let drift = w.plate_drift();
        let pose = w.part_pose();
        let ex = ExactEvaluator::new(self.part, &self.simulated);
        let (upper, lower) = w.tip_lines();
        let u = ex.from_pose(pose[0], pose[2]);
        let plate_minus_g = end_state::plates_against_g(&[&ex], u, upper - lower, 0.0);
        let end = RigidSqueezeEnd {
            x: pose[0],
            y: pose[1],
            theta: pose[2],
            g: w.plate_distance(),
            escaped: raw.escaped,
            at_rest: raw.at_rest,
            ending: if raw.at_rest {
                Ending::Rest
            } else {
                Ending::StepCap
            },
            shakes: 0,
            penetration: self.penetration(&w),
            plate_minus_g,
            contacts: raw.contacts,
            steps: raw.steps,
            frames,
        };
        (end, drift)
    }
}

/// The gripper the engine simulates: the real one, or for point fingers discs of the tip
/// balls' radius (`point_radius` D).
pub fn simulated_gripper(part: &Part, gripper: &Gripper, opts: &EngineOptions) -> Gripper {
    if gripper.finger_radius() > 0.0 {
        return gripper.clone();
    }
    Gripper::new(
        gripper.fingers(),
        opts.point_radius * part.diameter(),
        gripper.stroke(),
    )
    .unwrap_or_else(|_| gripper.clone())
}

/// Squeezes the part from (x, theta) (a [`RigidSqueezer`] for one squeeze; the report's
/// default persistence tolerance, 1e-4 D).
pub fn squeeze(
    part: &Part,
    gripper: &Gripper,
    x: f64,
    theta: f64,
    opts: &EngineOptions,
    record: usize,
) -> RigidSqueezeEnd {
    RigidSqueezer::new(part, gripper, 1e-4 * part.diameter(), opts).squeeze(x, theta, record)
}

/// [`RigidSqueezer::static_check`] for one pose.
pub fn static_check(
    part: &Part,
    gripper: &Gripper,
    x: f64,
    theta: f64,
    opts: &EngineOptions,
) -> (RigidSqueezeEnd, f64) {
    RigidSqueezer::new(part, gripper, 1e-4 * part.diameter(), opts).static_check(x, theta)
}
