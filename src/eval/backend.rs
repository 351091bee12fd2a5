//! The one seam between the callers and the evaluators: an [`Evaluator`] is opened once
//! per run from a [`BackendChoice`] and the GPU options, and every surface of the run is
//! evaluated through it.
//!
//! - Opening chooses the backend and, for the GPU, probes the adapters, creates the device
//!   and builds the pipeline, once; the seconds this takes are `setup_s`, reported in every
//!   [`BackendInfo`] of the run and never counted in an evaluation's time.
//! - `auto` takes a hardware GPU when there is one, else the CPU path: with a note only
//!   when there is simply no hardware adapter, with a note and a warning when the GPU
//!   faulted (a named adapter is missing, the device could not be made). A GPU fault
//!   while evaluating (device lost, out of memory, validation) makes the CPU path compute
//!   that surface and every later one, with the note and a warning. `gpu` turns each of
//!   these into an error; bad input is an input error on every backend, never a fallback.
//! - Warnings are kept, not printed: the binary prints [`Evaluator::take_warnings`].
//!
//! A new backend is a variant of [`Backend`] and of [`BackendChoice`], an arm of `Engine`
//! here, and its own file.

use std::borrow::Borrow;
use std::sync::Mutex;
use std::time::Instant;

use super::gpu::{GpuEvaluator, GpuOptions, SelectError};
use super::{cpu, reference, Backend, BackendChoice, BackendInfo, Surface};
use crate::error::{Error, Result};
use crate::model::{GridAxes, Gripper, Part};

/// The evaluator a run opened.
enum Engine {
    Reference,
    Cpu,
    Gpu(Box<GpuEvaluator>),
    /// A GPU that faults at every evaluation (the unit tests of the fallbacks).
    #[cfg(test)]
    Faulty,
}

impl Engine {
    /// The surfaces of `jobs` over `axes` into `out`, in order (inputs already checked;
    /// one surface per job, each reshaped to `axes` and every cell overwritten).
    fn run_into(
        &self,
        jobs: &[(&Part, &Gripper)],
        axes: &GridAxes,
        out: &mut [Surface],
    ) -> Result<()> {
        match self {
            Engine::Reference => {
                for ((p, g), s) in jobs.iter().zip(out) {
                    reference::evaluate_into(p, g, axes, s);
                }
                Ok(())
            }
            Engine::Cpu => {
                cpu_into(jobs, axes, out);
                Ok(())
            }
            // One batch: every job's rows are tiles of the same submissions.
            Engine::Gpu(ev) => ev.evaluate_batch_into(jobs, axes, out).map(|_| ()),
            #[cfg(test)]
            Engine::Faulty => Err(Error::Gpu("device lost (test)".into())),
        }
    }

    fn info(&self, setup_s: f64) -> BackendInfo {
        match self {
            Engine::Reference => BackendInfo::host(Backend::Reference, setup_s),
            Engine::Cpu => BackendInfo::host(Backend::Cpu, setup_s),
            Engine::Gpu(ev) => {
                let s = ev.info();
                BackendInfo {
                    backend: Backend::Gpu,
                    adapter: Some(s.name.clone()),
                    driver: Some(format!("{} {}", s.driver, s.driver_info).trim().to_string()),
                    note: None,
                    setup_s,
                }
            }
            #[cfg(test)]
            Engine::Faulty => BackendInfo {
                adapter: Some("faulty".into()),
                ..BackendInfo::host(Backend::Gpu, setup_s)
            },
        }
    }
}

fn cpu_into(jobs: &[(&Part, &Gripper)], axes: &GridAxes, out: &mut [Surface]) {
    for ((p, g), s) in jobs.iter().zip(out) {
        cpu::evaluate_into(p, g, axes, s);
    }
}

/// What changes while a run goes on.
#[derive(Default)]
struct State {
    /// Set when `auto` fell back at evaluation time: the CPU path computes from then on.
    fallback: Option<BackendInfo>,
    warnings: Vec<String>,
    /// How many of `warnings` `take_warnings` has handed out.
    taken: usize,
}

/// The backend of one run: opened once, then used for every evaluation.
pub struct Evaluator {
    choice: BackendChoice,
    engine: Engine,
    /// What computes the surfaces unless a fallback happens.
    opened: BackendInfo,
    state: Mutex<State>,
}

impl std::fmt::Debug for Evaluator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Evaluator")
            .field("choice", &self.choice)
            .field("info", &self.info())
            .finish()
    }
}

fn auto_note(why: &str) -> String {
    format!("auto: {why}; computed on the CPU path")
}

impl Evaluator {
    /// Opens the backend `choice` asks for (see [`BackendChoice`]). `opts` names an
    /// adapter and caps GPU tiles; `gpu` takes any adapter, software included; `auto`
    /// takes a software adapter only when `opts.allow_software` (default: it does not).
    /// Errors: `gpu` without a usable adapter (`Error::Gpu`, naming the adapter).
    pub fn open(choice: BackendChoice, opts: &GpuOptions) -> Result<Evaluator> {
        let t0 = Instant::now();
        let mut note = None;
        let mut warnings = Vec::new();
        if let (BackendChoice::Cpu | BackendChoice::Reference, Some(a)) = (choice, &opts.adapter) {
            warnings.push(format!(
                "the adapter '{a}' is ignored: the {} backend does not use a GPU",
                super::value_name(&choice)
            ));
        }
        if matches!(choice, BackendChoice::Auto | BackendChoice::Gpu) {
            warnings.extend(super::gpu::backend_env_warning());
        }
        let engine = match choice {
            BackendChoice::Reference => Engine::Reference,
            BackendChoice::Cpu => Engine::Cpu,
            BackendChoice::Gpu => Engine::Gpu(Box::new(GpuEvaluator::new(&GpuOptions {
                allow_software: true,
                ..opts.clone()
            })?)),
            BackendChoice::Auto => match GpuEvaluator::build(opts) {
                Ok(ev) => Engine::Gpu(Box::new(ev)),
                // Nothing suitable present: the CPU path, quietly (the note says why).
                Err(SelectError::Absent(m)) => {
                    note = Some(auto_note(&m));
                    Engine::Cpu
                }
                Err(SelectError::Fault(m)) => {
                    warnings.push(format!("GPU path failed, using the CPU path: {m}"));
                    note = Some(auto_note(&m));
                    Engine::Cpu
                }
            },
        };
        let opened = BackendInfo {
            note,
            ..engine.info(t0.elapsed().as_secs_f64())
        };
        Ok(Evaluator {
            choice,
            engine,
            opened,
            state: Mutex::new(State {
                warnings,
                ..Default::default()
            }),
        })
    }

    /// The fast CPU path (cannot fail to open).
    pub fn cpu() -> Evaluator {
        Self::host(BackendChoice::Cpu, Engine::Cpu)
    }

    /// The f64 reference (cannot fail to open).
    pub fn reference() -> Evaluator {
        Self::host(BackendChoice::Reference, Engine::Reference)
    }

    fn host(choice: BackendChoice, engine: Engine) -> Evaluator {
        Evaluator {
            choice,
            opened: engine.info(0.0),
            engine,
            state: Mutex::default(),
        }
    }

    /// The choice it was opened with.
    pub fn choice(&self) -> BackendChoice {
        self.choice
    }

    /// What computes the next surface: the backend opened, or after a fallback the CPU
    /// path with the note saying why.
    pub fn info(&self) -> BackendInfo {
        self.state()
            .fallback
            .clone()
            .unwrap_or_else(|| self.opened.clone())
    }

    /// Seconds spent opening (probing adapters, creating the device), once per run.
    pub fn setup_s(&self) -> f64 {
        self.opened.setup_s
    }

    /// The GPU evaluator, when one was opened (for GPU timings; after a fallback it is
    /// still here, but the surfaces come from the CPU path).
    pub fn gpu(&self) -> Option<&GpuEvaluator> {
        match &self.engine {
            Engine::Gpu(ev) => Some(ev),
            _ => None,
        }
    }

    /// Every warning of the run so far (a fallback after a GPU fault), for the binary to
    /// print; the library prints nothing.
    pub fn warnings(&self) -> Vec<String> {
        self.state().warnings.clone()
    }

    /// The warnings not handed out by an earlier call (to print each one once).
    pub fn take_warnings(&self) -> Vec<String> {
        let mut s = self.state();
        let new = s.warnings[s.taken..].to_vec();
        s.taken = s.warnings.len();
        new
    }

    fn state(&self) -> std::sync::MutexGuard<'_, State> {
        // A panic elsewhere cannot leave State half-written: keep going.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// G over `axes` for one part and gripper, and what computed it.
    pub fn evaluate(
        &self,
        part: &Part,
        gripper: &Gripper,
        axes: &GridAxes,
    ) -> Result<(Surface, BackendInfo)> {
        let mut v = self.evaluate_many(&[(part, gripper)], axes)?;
        Ok(v.pop().expect("one job, one surface"))
    }

    /// Like [`Self::evaluate`], into `out` (any surface evaluated before, of any grid),
    /// whose buffer is reused when it holds enough cells: a caller that evaluates many
    /// surfaces of one size in turn saves the page faults of a fresh output, which on a
    /// 4096^2 grid cost more than the CPU path's evaluation (BENCHMARKS.md). The result
    /// equals [`Self::evaluate`]'s bit for bit. On an error `out`'s values are unspecified.
    pub fn evaluate_into(
        &self,
        part: &Part,
        gripper: &Gripper,
        axes: &GridAxes,
        out: &mut Surface,
    ) -> Result<BackendInfo> {
        let jobs = [(part, gripper)];
        self.check(&jobs, axes)?;
        self.run_into(&jobs, axes, std::slice::from_mut(out))
    }

    /// G over one grid for many (part, gripper) pairs (owned or borrowed), in order: one
    /// GPU batch on the GPU (no round trip per pair), pair by pair on the host paths.
    pub fn evaluate_many<P: Borrow<Part>, G: Borrow<Gripper>>(
        &self,
        jobs: &[(P, G)],
        axes: &GridAxes,
    ) -> Result<Vec<(Surface, BackendInfo)>> {
        let refs: Vec<(&Part, &Gripper)> =
            jobs.iter().map(|(p, g)| (p.borrow(), g.borrow())).collect();
        self.check(&refs, axes)?;
        let mut out: Vec<Surface> = refs.iter().map(|_| Surface::zeroed(axes)).collect();
        let info = self.run_into(&refs, axes, &mut out)?;
        Ok(out.into_iter().map(|s| (s, info.clone())).collect())
    }

    /// Refuses what no backend can compute: a grid or a set of surfaces too large for
    /// memory, a part too far out for f32 (an input error on every backend, never a
    /// reason to fall back).
    fn check(&self, jobs: &[(&Part, &Gripper)], axes: &GridAxes) -> Result<()> {
        axes.check_memory(4)?;
        for (part, gripper) in jobs {
            super::check_representable(part, gripper, Some(axes))?;
        }
        if jobs.len() > 1 {
            (axes.cells() as u64)
                .checked_mul(jobs.len() as u64)
                .and_then(|c| c.checked_mul(4))
                .filter(|&b| b <= crate::model::grid::available_memory() / 4 * 3)
                .ok_or_else(|| {
                    Error::Invalid(format!(
                        "{} surfaces of {} x {} do not fit in memory",
                        jobs.len(),
                        axes.nx(),
                        axes.ntheta()
                    ))
                })?;
        }
        Ok(())
    }

    /// Evaluates `jobs` (checked) into `out` (one surface each) on the backend opened, or
    /// after a fallback on the CPU path; returns what computed them. A stop asked for
    /// ([`crate::cancel`]) ends it with `Error::Interrupted`.
    fn run_into(
        &self,
        jobs: &[(&Part, &Gripper)],
        axes: &GridAxes,
        out: &mut [Surface],
    ) -> Result<BackendInfo> {
        let info = self.run_uncancelled(jobs, axes, out)?;
        // The host paths skip their remaining rows when a stop is asked for.
        crate::cancel::current().check()?;
        Ok(info)
    }

    fn run_uncancelled(
        &self,
        jobs: &[(&Part, &Gripper)],
        axes: &GridAxes,
        out: &mut [Surface],
    ) -> Result<BackendInfo> {
        if jobs.is_empty() {
            return Ok(self.info());
        }
        let fallback = self.state().fallback.clone();
        if let Some(info) = fallback {
            cpu_into(jobs, axes, out);
            return Ok(info);
        }
        match self.engine.run_into(jobs, axes, out) {
            Ok(()) => Ok(self.opened.clone()),
            Err(Error::Gpu(m)) if self.choice == BackendChoice::Auto => {
                let info = {
                    let mut s = self.state();
                    s.warnings
                        .push(format!("GPU path failed, using the CPU path: {m}"));
                    let info = BackendInfo {
                        note: Some(auto_note(&m)),
                        ..BackendInfo::host(Backend::Cpu, self.opened.setup_s)
                    };
                    s.fallback = Some(info.clone());
                    info
                };
                // Every cell again: the GPU may have filled some tiles before it faulted.
                cpu_into(jobs, axes, out);
                Ok(info)
            }
            Err(e) => Err(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> (Part, Gripper, GridAxes) {
        let part = Part::from_vertices(
            "square",
            "mm",
            &[[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]],
            crate::Origin::Centroid,
        )
        .unwrap();
        let g = Gripper::new([-0.5, 0.5, -0.5, 0.5], 0.0, Default::default()).unwrap();
        let axes = GridAxes::new(-3.0, 3.0, 16, 12).unwrap();
        (part, g, axes)
    }

    #[test]
    fn host_evaluators_report_themselves() {
        let (p, g, axes) = square();
        let (_, i) = Evaluator::reference().evaluate(&p, &g, &axes).unwrap();
        assert_eq!(i.backend, Backend::Reference);
        let (_, i) = Evaluator::cpu().evaluate(&p, &g, &axes).unwrap();
        assert_eq!(i.backend, Backend::Cpu);
        assert!(Evaluator::cpu().warnings().is_empty());
    }

    fn faulty(choice: BackendChoice) -> Evaluator {
        Evaluator {
            choice,
            opened: Engine::Faulty.info(0.25),
            engine: Engine::Faulty,
            state: Mutex::default(),
        }
    }

    #[test]
    fn auto_falls_back_when_the_gpu_faults_while_evaluating() {
        let (p, g, axes) = square();
        let ev = faulty(BackendChoice::Auto);
        assert_eq!(ev.info().backend, Backend::Gpu);
        let (s, info) = ev.evaluate(&p, &g, &axes).unwrap();
        assert_eq!(s, cpu::evaluate(&p, &g, &axes));
        assert_eq!(info.backend, Backend::Cpu);
        assert_eq!(info.setup_s, 0.25);
        let note = info.note.unwrap();
        assert!(note.starts_with("auto: device lost (test)"), "{note}");
        assert_eq!(ev.warnings().len(), 1);
        assert!(ev.warnings()[0].contains("device lost (test)"));
        // From then on the CPU path, with the same note and no new warning.
        assert_eq!(ev.info().backend, Backend::Cpu);
        let many = ev.evaluate_many(&[(&p, &g), (&p, &g)], &axes).unwrap();
        assert!(many
            .iter()
            .all(|(_, i)| i.backend == Backend::Cpu && i.note.as_deref() == Some(note.as_str())));
        assert_eq!(ev.take_warnings().len(), 1);
    }

    #[test]
    fn auto_falls_back_into_the_given_surface() {
        let (p, g, axes) = square();
        let ev = faulty(BackendChoice::Auto);
        // An earlier surface of another grid, with other values.
        let other = GridAxes::new(-2.0, 2.0, 9, 30).unwrap();
        let mut s = cpu::evaluate(&p, &g, &other);
        let info = ev.evaluate_into(&p, &g, &axes, &mut s).unwrap();
        assert_eq!(info.backend, Backend::Cpu);
        assert_eq!(s, cpu::evaluate(&p, &g, &axes));
        assert_eq!(ev.warnings().len(), 1);
        // The gpu choice refuses, as `evaluate` does.
        let e = faulty(BackendChoice::Gpu)
            .evaluate_into(&p, &g, &axes, &mut s)
            .unwrap_err();
        assert!(matches!(e, Error::Gpu(_)), "{e}");
    }

    #[test]
    fn gpu_choice_fails_when_the_gpu_faults_while_evaluating() {
        let (p, g, axes) = square();
        let ev = faulty(BackendChoice::Gpu);
        let e = ev.evaluate(&p, &g, &axes).unwrap_err();
        assert!(matches!(e, Error::Gpu(_)), "{e}");
        assert!(ev.warnings().is_empty());
        assert_eq!(ev.info().backend, Backend::Gpu);
    }

    #[test]
    fn bad_input_is_refused_before_any_fallback() {
        // Parts and grippers cannot be invalid; a set of surfaces too large for memory is
        // the input error left, refused before the GPU (which would fault) is tried.
        let (p, g, axes) = square();
        let big = GridAxes::new(-1.0, 1.0, 1 << 14, 1 << 14).unwrap();
        let jobs = vec![(&p, &g); 1 << 10];
        let ev = faulty(BackendChoice::Auto);
        let e = ev.evaluate_many(&jobs, &big).unwrap_err();
        assert!(!matches!(e, Error::Gpu(_)), "{e}");
        assert_eq!(ev.info().backend, Backend::Gpu);
        assert!(ev
            .evaluate_many::<&Part, &Gripper>(&[], &axes)
            .unwrap()
            .is_empty());
    }

    #[test]
    fn take_warnings_hands_each_out_once() {
        let ev = Evaluator::cpu();
        ev.state().warnings.push("one".into());
        assert_eq!(ev.take_warnings(), ["one"]);
        assert!(ev.take_warnings().is_empty());
        ev.state().warnings.push("two".into());
        assert_eq!(ev.take_warnings(), ["two"]);
        assert_eq!(ev.warnings(), ["one", "two"]);
    }
}
