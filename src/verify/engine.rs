//! The rigid-body squeeze in rapier2d (its f64 build): the part, the two plates and their
//! pegs, and the loop that closes the plates until everything is at rest.
//!
//! The part is one dynamic body made of convex pieces (the polygon itself when it is
//! convex, otherwise an ear-clipping triangulation merged into convex pieces), with no
//! friction, no gravity and strong damping, so that it moves quasi-statically. Each plate
//! is a dynamic body on a prismatic joint along y carrying its two pegs: the tip (a ball of
//! the finger radius, or a tiny one for point fingers) and the shaft behind it out to the
//! plate (a cuboid as wide as the tip). A constant force pushes each plate towards the
//! other. The plates are much heavier than the part. The engine runs in the part's units
//! with `length_unit` set to its diameter, so every tolerance of the engine is a fraction of
//! the part's size.

use rapier2d_f64::parry::transformation::hertel_mehlhorn;
use rapier2d_f64::prelude::*;

use crate::analysis::exact::ExactEvaluator;
use crate::geometry::{self, orient_exact};
use crate::model::{Gripper, Part};

/// The engine as recorded in verify.json.
pub const ENGINE: &str = "rapier2d-f64 0.36 (prismatic plates, frictionless, quasi-static)";

/// Knobs of the simulation, all lengths as fractions of the part's diameter `D`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineOptions {
    /// The plates start this far (in total) beyond touching the part at the start pose.
    pub open_gap: f64,
    /// Radius of a point finger's tip ball and half-width of its shaft.
    pub point_radius: f64,
    /// Time step (the engine's seconds; only the ratio to the time constants matters).
    pub dt: f64,
    /// Natural frequency of the contacts (the engine's default is 30 Hz).
    pub contact_hz: f64,
    /// Solver iterations per step.
    pub iterations: usize,
    /// The engine loop stops when the plates, the part and its turn (times the part's
    /// radius) have all moved less than `rest_motion` D over each of two consecutive
    /// windows of `rest_steps` steps; whether the stop is a rest is the rest check's call
    /// (`rest_check`), so this only has to tell that the bodies have all but stopped.
    pub rest_motion: f64,
    pub rest_steps: usize,
    /// The squeeze is given up (not at rest) after this many steps, shakes included.
    pub max_steps: usize,
    /// A stop from which a descent on the exact G gets lower by more than this (in D) or
    /// the persistence tolerance, whichever is larger, is no rest: the part is shaken
    /// on. Below it the engine's own resolution (its contacts' softness, the tip balls)
    /// does not tell a stop from the minimum.
    pub rest_drop: f64,
    /// The constant force on each plate, per unit of D (the part weighs 1).
    pub push: f64,
    /// Continuous collision detection on the part and the plates (off only to show what
    /// the end-state check catches without it).
    pub ccd: bool,
    /// An end state with a peg deeper than this in the part, or the plates at rest
    /// further than this from the exact G, is an engine fault.
    pub fault_threshold: f64,
}

impl Default for EngineOptions {
    fn default() -> Self {
        EngineOptions {
            open_gap: 0.02,
            point_radius: 1e-4,
            dt: 1.0 / 30.0,
            iterations: 16,
            contact_hz: 120.0,
            rest_motion: 1e-6,
            rest_steps: 40,
            max_steps: 20_000,
            fault_threshold: 1e-4,
            ccd: true,
            push: 2.5,
            rest_drop: 2.5e-4,
        }
    }
}

/// Masses and forces in the engine's units: the part weighs 1.
const PART_MASS: f64 = 1.0;
/// "Much heavier than the part".
const PLATE_MASS: f64 = 100.0;
/// Damping rates (1/s): the part's strong damping keeps it quasi-static; the plates' makes
/// them close at a steady speed instead of accelerating into the part.
const PART_LIN_DAMPING: f64 = 20.0;
const PART_ANG_DAMPING: f64 = 20.0;
const PLATE_DAMPING: f64 = 20.0;

/// Where a body is at one moment: for the animation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// The part's pose (x, y, theta).
    pub part: [f64; 3],
    /// Heights of the upper and the lower plate's tip centres.
    pub upper: f64,
    pub lower: f64,
}

/// How a squeeze ended (verify.json's `ended`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ending {
    /// The bodies stopped, and no pose reachable downhill on the exact G is lower by more
    /// than the persistence tolerance.
    Rest,
    /// As `rest`, after one or more shakes: the engine had stopped on a slope, the part was
    /// moved to the lowest pose a descent on the exact G reached from there, and squeezed
    /// again.
    Shaken,
    /// The step budget ran out (or the shakes did) before a rest.
    StepCap,
    /// The part left the gripper.
    Escaped,
    /// The end state contradicts the geometry: a peg lies deeper than the fault threshold
    /// in the part, or the plates at rest are not at the exact G of the simulated
    /// geometry. Never a verdict on the analysis.
    EngineFault,
}

impl Ending {
    pub fn name(self) -> &'static str {
        match self {
            Ending::Rest => "rest",
            Ending::Shaken => "shaken",
            Ending::StepCap => "step_cap",
            Ending::Escaped => "escaped",
            Ending::EngineFault => "engine_fault",
        }
    }
}

/// The end of one squeeze.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidSqueezeEnd {
    pub x: f64,
    /// The part's height at rest (the model's y*).
    pub y: f64,
    pub theta: f64,
    /// Plate distance at rest (between the two lines of nominal tip points).
    pub g: f64,
    /// The part left the gripper: one plate holds nothing, or the plates passed each
    /// other.
    pub escaped: bool,
    /// The squeeze came to rest (`rest` or `shaken`) within `max_steps`.
    pub at_rest: bool,
    pub ending: Ending,
    /// Times the part was moved off a slope and squeezed again.
    pub shakes: usize,
    /// The largest penetration of any peg into the part at the end (part units;
    /// [`end_state`](super::end_state)).
    pub penetration: f64,
    /// The plate distance less the exact G of the simulated geometry at the end pose (part
    /// units; 0 when the part escaped or G is infinite there).
    pub plate_minus_g: f64,
    /// Contact points between the part and the pegs at rest.
    pub contacts: usize,
    pub steps: usize,
    /// Every `record`-th step (empty when not recorded).
    pub frames: Vec<Frame>,
}

/// What one run of the engine loop saw, before the end state is checked.
pub(super) struct RawEnd {
    pub(super) escaped: bool,
    pub(super) at_rest: bool,
    pub(super) contacts: usize,
    pub(super) steps: usize,
}

/// Splits a counter-clockwise simple polygon into convex pieces (counter-clockwise): the
/// polygon itself when it is convex, else an earcut triangulation (O(n log n) on real
/// outlines) merged by Hertel-Mehlhorn. Zero-area triangles (collinear runs) are left
/// out: they cover nothing.
pub fn convex_pieces(poly: &[[f64; 2]]) -> Vec<Vec<[f64; 2]>> {
    let n = poly.len();
    if (0..n).all(|i| geometry::orient(poly[i], poly[(i + 1) % n], poly[(i + 2) % n]) >= 0.0) {
        return vec![poly.to_vec()];
    }
    let mut flat: Vec<u32> = Vec::with_capacity(3 * n);
    earcut::Earcut::new().earcut(poly.iter().copied(), &[] as &[u32], &mut flat);
    let orient = |a: usize, b: usize, c: usize| orient_exact(poly[a], poly[b], poly[c]);
    let tris: Vec<[u32; 3]> = flat
        .chunks_exact(3)
        .filter_map(|t| {
            let o = orient(t[0] as usize, t[1] as usize, t[2] as usize);
            if o > 0.0 {
                Some([t[0], t[1], t[2]])
            } else if o < 0.0 {
                Some([t[0], t[2], t[1]])
            } else {
                None
            }
        })
        .collect();
    let pts: Vec<Vector> = poly.iter().map(|p| Vector::new(p[0], p[1])).collect();
    hertel_mehlhorn(&pts, &tris)
        .into_iter()
        .map(|piece| piece.into_iter().map(|v| [v.x, v.y]).collect())
        .collect()
}

/// The part's collision shape, built once per verification and shared by every squeeze
/// (the convex decomposition costs more than a squeeze on a part of a few thousand
/// vertices).
#[derive(Clone)]
pub struct PartShape {
    pieces: Vec<(Pose, SharedShape)>,
}

impl PartShape {
    pub fn new(part: &Part) -> PartShape {
        let pieces = convex_pieces(part.vertices())
            .into_iter()
            .filter_map(|p| {
                let pts: Vec<Vector> = p.iter().map(|q| Vector::new(q[0], q[1])).collect();
                SharedShape::convex_polyline(pts).map(|s| (Pose::IDENTITY, s))
            })
            .collect();
        PartShape { pieces }
    }
    /// Convex pieces in the compound.
    pub fn pieces(&self) -> usize {
        self.pieces.len()
    }
}

/// The plate distance with the part placed at (x, y*, theta): G's prediction for the
/// rest of the plates.
fn start_heights(ex: &ExactEvaluator, x: f64, theta: f64) -> (f64, f64) {
    let h = ex.heights(ex.from_pose(x, theta));
    let top = h[0].max(h[1]);
    let bot = h[2].min(h[3]);
    (top, bot)
}

/// One squeeze world.
pub struct World {
    world: PhysicsWorld,
    part: RigidBodyHandle,
    upper: RigidBodyHandle,
    lower: RigidBodyHandle,
    part_collider: ColliderHandle,
    /// The part's diameter and radius.
    diameter: f64,
    rho: f64,
    /// Offset of the tip-centre line from the nominal tip point (a point finger's ball
    /// sits this far beyond the point it stands for, on each plate).
    tip_offset: f64,
    opts: EngineOptions,
}

/// Where the squeeze starts: the part's y (centred between the plates, the model's y*),
/// the pegs' ball radius and the point fingers' tip offset, and each plate's distance
/// from the centre line (`opts.open_gap` D beyond touching, within the stroke).
fn start_placement(
    part: &Part,
    gripper: &Gripper,
    x: f64,
    theta: f64,
    opts: &EngineOptions,
) -> (f64, f64, f64, f64) {
    let d = part.diameter();
    let ex = ExactEvaluator::new(part, gripper);
    let (top, bot) = start_heights(&ex, x, theta);
    // Centre the part between the plates (the model's y*); with both plates at equal
    // speed they touch it together.
    let y = if top.is_finite() && bot.is_finite() {
        -(top + bot) / 2.0
    } else {
        0.0
    };
    let g0 = if top.is_finite() && bot.is_finite() {
        top - bot
    } else {
        d
    };
    let r = gripper.finger_radius();
    let (ball, tip_offset) = if r > 0.0 {
        (r, 0.0)
    } else {
        let e = opts.point_radius * d;
        (e, e)
    };
    let mut open = (g0 + opts.open_gap * d) / 2.0 + tip_offset;
    let smax = gripper.stroke().max();
    if smax.is_finite() {
        open = open.min(smax / 2.0 + tip_offset);
    }
    (y, ball, tip_offset, open)
}

/// The engine's settings for a part of diameter `d`.
fn configure(world: &mut PhysicsWorld, d: f64, opts: &EngineOptions) {
    world.gravity = Vector::ZERO;
    let ip = &mut world.integration_parameters;
    ip.length_unit = d;
    ip.dt = opts.dt;
    ip.num_solver_iterations = opts.iterations;
    // The engine's slop and corrective limits are fractions of length_unit; its game
    // defaults (half a percent of the part) are far coarser than the check needs.
    ip.normalized_allowed_linear_error = 1e-7;
    ip.normalized_prediction_distance = 0.01;
    // Recycled contacts would keep a stale manifold while the part slides along a
    // peg; each step's contacts are recomputed.
    ip.contact_recycling = false;
    // Stiffer contacts than the engine's 30 Hz: at rest each contact is a spring
    // compressed by its share of the push, so the pegs sink into the part by about
    // push / frequency^2; the defaults keep that near 1e-5 D, a tenth of the tip
    // balls' radius (BENCHMARKS.md has the settings tried).
    ip.contact_softness.natural_frequency = opts.contact_hz;
}

/// The part's body (fixed for the static check) at pose (x, y, theta) and its collider.
fn insert_part(
    world: &mut PhysicsWorld,
    part: &Part,
    shape: &PartShape,
    [x, y, theta]: [f64; 3],
    fixed: bool,
    opts: &EngineOptions,
) -> (RigidBodyHandle, ColliderHandle) {
    let part_body = if fixed {
        RigidBodyBuilder::fixed()
    } else {
        RigidBodyBuilder::dynamic()
    }
    .translation(Vector::new(x, y))
    .rotation(theta)
    .linear_damping(PART_LIN_DAMPING)
    .angular_damping(PART_ANG_DAMPING)
    .can_sleep(false)
    .ccd_enabled(opts.ccd);
    let part_h = world.bodies.insert(part_body);
    let area: f64 = part.area();
    let part_col = ColliderBuilder::compound(shape.pieces.clone())
        .density(PART_MASS / area)
        .friction(0.0)
        .friction_combine_rule(CoefficientCombineRule::Min)
        .restitution(0.0)
        .collision_groups(InteractionGroups::new(
            GROUP_PART,
            GROUP_PEGS,
            InteractionTestMode::And,
        ));
    let part_collider = world
        .colliders
        .insert_with_parent(part_col, part_h, &mut world.bodies);

    (part_h, part_collider)
}

/// The pegs' size and the plates' start: ball radius, each plate's distance from the
/// centre line, the part's diameter.
#[derive(Clone, Copy)]
struct Pegs {
    ball: f64,
    open: f64,
    d: f64,
}

/// One plate (sign +1: the upper plate, its pegs reaching down to their tips; -1: the
/// lower) with its pegs at `xs`, on a prismatic joint to the ground along y, pushed
/// towards the part.
fn insert_plate(
    world: &mut PhysicsWorld,
    ground: RigidBodyHandle,
    sign: f64,
    xs: [f64; 2],
    pegs: Pegs,
    opts: &EngineOptions,
) -> RigidBodyHandle {
    let Pegs { ball, open, d } = pegs;
    // Shafts long enough that the part never reaches their far end (the plate).
    let shaft = 2.0 * d;
    let body = RigidBodyBuilder::dynamic()
        .translation(Vector::new(0.0, sign * open))
        .linear_damping(PLATE_DAMPING)
        // The joint alone is a soft constraint: a sharp corner pressing a shaft
        // sideways moved a plate by a fifth of D. Locking x and the turn on the
        // body itself makes "only y" exact; the joint stays as the slide.
        .enabled_translations(false, true)
        .lock_rotations()
        .can_sleep(false)
        .ccd_enabled(opts.ccd);
    let h = world.bodies.insert(body);
    let groups = InteractionGroups::new(GROUP_PEGS, GROUP_PART, InteractionTestMode::And);
    let n_col = 4.0;
    for &fx in &xs {
        let tip = ColliderBuilder::ball(ball)
            .translation(Vector::new(fx, 0.0))
            .friction(0.0)
            .restitution(0.0)
            .mass(PLATE_MASS / n_col)
            .collision_groups(groups);
        world
            .colliders
            .insert_with_parent(tip, h, &mut world.bodies);
        let sh = ColliderBuilder::cuboid(ball, shaft / 2.0)
            .translation(Vector::new(fx, sign * shaft / 2.0))
            .friction(0.0)
            .restitution(0.0)
            .mass(PLATE_MASS / n_col)
            .collision_groups(groups);
        world.colliders.insert_with_parent(sh, h, &mut world.bodies);
    }
    // Only y motion: a prismatic joint to the ground along y through the plate's
    // own origin.
    let joint = PrismaticJointBuilder::new(Vector::Y)
        .local_anchor1(Vector::new(0.0, sign * open))
        .local_anchor2(Vector::ZERO)
        // The plates may pass each other (that is an escape), but not fly off.
        .limits([-(open + 2.0 * d), 2.0 * d]);
    world.impulse_joints.insert(ground, h, joint, true);
    if let Some(b) = world.bodies.get_mut(h) {
        b.add_force(Vector::new(0.0, -sign * opts.push * d), true);
    }
    h
}

const GROUP_PART: Group = Group::GROUP_1;
const GROUP_PEGS: Group = Group::GROUP_2;

impl World {
    /// The part at (x, y*, theta) with the plates `opts.open_gap` D beyond touching it.
    /// `fixed`: the part cannot move (the static check).
    pub fn new(
        part: &Part,
        shape: &PartShape,
        gripper: &Gripper,
        x: f64,
        theta: f64,
        fixed: bool,
        opts: &EngineOptions,
    ) -> World {
        let d = part.diameter();
        let (y, ball, tip_offset, open) = start_placement(part, gripper, x, theta, opts);
        let mut world = PhysicsWorld::new();
        configure(&mut world, d, opts);
        let ground = world.bodies.insert(RigidBodyBuilder::fixed());
        let (part_h, part_collider) =
            insert_part(&mut world, part, shape, [x, y, theta], fixed, opts);
        let f = gripper.fingers();
        let pegs = Pegs { ball, open, d };
        let upper = insert_plate(&mut world, ground, 1.0, [f[0], f[1]], pegs, opts);
        let lower = insert_plate(&mut world, ground, -1.0, [f[2], f[3]], pegs, opts);
        World {
            world,
            part: part_h,
            upper,
            lower,
            part_collider,
            diameter: d,
            rho: part.radius(),
            tip_offset,
            opts: *opts,
        }
    }

    fn plate_y(&self, h: RigidBodyHandle) -> f64 {
        self.world.bodies[h].translation().y
    }

    /// The plate distance between the nominal tip lines.
    pub fn plate_distance(&self) -> f64 {
        self.plate_y(self.upper) - self.plate_y(self.lower) - 2.0 * self.tip_offset
    }

    /// The part's pose (x, y, theta).
    pub fn part_pose(&self) -> [f64; 3] {
        let b = &self.world.bodies[self.part];
        let t = b.translation();
        [t.x, t.y, b.rotation().angle()]
    }

    /// How far each plate's origin has left its line x = 0, and its turn (the joint's
    /// residual: zero for a joint that only allows y motion).
    pub fn plate_drift(&self) -> f64 {
        [self.upper, self.lower]
            .iter()
            .map(|&h| {
                let b = &self.world.bodies[h];
                b.translation()
                    .x
                    .abs()
                    .max(b.rotation().angle().abs() * self.diameter)
            })
            .fold(0.0, f64::max)
    }

    fn frame(&self) -> Frame {
        Frame {
            part: self.part_pose(),
            upper: self.plate_y(self.upper) - self.tip_offset,
            lower: self.plate_y(self.lower) + self.tip_offset,
        }
    }

    /// Contact points between the part and each plate's pegs, within the engine's contact
    /// slop (a tiny fraction of D).
    fn contacts(&self) -> (usize, usize) {
        let tol = 1e-6 * self.diameter;
        let mut up = 0;
        let mut lo = 0;
        for pair in self
            .world
            .narrow_phase
            .contact_pairs_with(self.part_collider)
        {
            let other = if pair.collider1 == self.part_collider {
                pair.collider2
            } else {
                pair.collider1
            };
            let n: usize = pair
                .manifolds()
                .iter()
                .map(|m| m.points.iter().filter(|p| p.dist <= tol).count())
                .sum();
            let is_upper = self.world.colliders[other].parent() == Some(self.upper);
            if is_upper {
                up += n;
            } else {
                lo += n;
            }
        }
        (up, lo)
    }

    /// Closes the plates until everything is at rest, the part escapes, or `budget`
    /// steps. Appends a frame every `record` steps (0: none) to `frames`.
    pub(super) fn run(&mut self, record: usize, budget: usize, frames: &mut Vec<Frame>) -> RawEnd {
        let d = self.diameter;
        let lim = self.opts.rest_motion * d;
        let window = self.opts.rest_steps.max(1);
        // The state at each of the last LONG_WINDOWS window boundaries, oldest first.
        let mut anchors =
            std::collections::VecDeque::from([(self.part_pose(), self.plate_distance())]);
        let mut still = 0;
        let mut steps = 0;
        let mut escaped = false;
        let mut at_rest = false;
        if record > 0 {
            frames.push(self.frame());
        }
        while steps < budget {
            self.world.step();
            steps += 1;
            if record > 0 && steps % record == 0 {
                frames.push(self.frame());
            }
            let d_now = self.plate_distance();
            // The plates have passed each other: nothing is between them any more.
            if d_now < -0.05 * d {
                escaped = true;
                break;
            }
            if steps % window != 0 {
                continue;
            }
            // Stopped: over two whole windows in a row nothing moved more than the
            // tolerance, or over the last LONG_WINDOWS windows together no more than
            // LONG_WINDOWS times it (net displacements, so a contact's jitter, which never
            // settles to exactly zero and at a many-contact V-bottom exceeds the tolerance
            // in every window, does not keep a squeeze going; whether the stop is a rest is
            // the rest check's call).
            let now = (self.part_pose(), d_now);
            let moved = |from: &([f64; 3], f64)| {
                (now.0[0] - from.0[0])
                    .abs()
                    .max((now.0[1] - from.0[1]).abs())
                    .max((now.0[2] - from.0[2]).abs() * self.rho)
                    .max((now.1 - from.1).abs())
            };
            let last = anchors.back().map_or(f64::INFINITY, &moved);
            let long = if anchors.len() > LONG_WINDOWS {
                anchors.front().map_or(f64::INFINITY, &moved)
            } else {
                f64::INFINITY
            };
            anchors.push_back(now);
            if anchors.len() > LONG_WINDOWS + 1 {
                anchors.pop_front();
            }
            still = if last < lim { still + 1 } else { 0 };
            if still >= 2 || long < LONG_WINDOWS as f64 * lim {
                at_rest = true;
                break;
            }
        }
        if record > 0 && steps % record != 0 {
            frames.push(self.frame());
        }
        let (up, lo) = self.contacts();
        // At rest, a plate that touches nothing has let the part go.
        if at_rest && (up == 0 || lo == 0) {
            escaped = true;
        }
        RawEnd {
            escaped,
            at_rest,
            contacts: up + lo,
            steps,
        }
    }

    /// The heights of the two plates' lines of tip centres (the simulated balls' centres).
    pub(super) fn tip_lines(&self) -> (f64, f64) {
        (self.plate_y(self.upper), self.plate_y(self.lower))
    }
}

/// Windows over which a net displacement below this many times the rest tolerance counts
/// as stopped ([`World::run`]).
const LONG_WINDOWS: usize = 10;
