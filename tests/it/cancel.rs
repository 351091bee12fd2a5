//! Cooperative cancellation (`formcage::cancel`): a set flag stops a surface evaluation on
//! every host path, an analysis and a verification with `Error::Interrupted`; a flag set
//! from another thread stops a long evaluation within a fraction of a second; the flag of
//! one thread does not touch computations on others.

use std::time::{Duration, Instant};

use formcage::analysis::{analyze, AnalyzeOptions};
use formcage::cancel::{self, Flag};
use formcage::verify::{self, VerifyOptions};
use formcage::{Error, Evaluator, GridAxes, Gripper, Origin, Part, Stroke};

fn case(n: usize) -> (Part, Gripper, GridAxes) {
    let part = Part::from_vertices(
        "t",
        "mm",
        &[[0.0, 0.0], [4.0, 0.0], [1.0, 3.0]],
        Origin::Centroid,
    )
    .unwrap();
    let g = Gripper::new([-1.0, 1.0, -1.0, 1.0], 0.0, Stroke::default()).unwrap();
    let axes = GridAxes::new(-6.0, 6.0, n, n).unwrap();
    (part, g, axes)
}

#[test]
fn a_set_flag_stops_evaluation_analysis_and_verification() {
    let (part, g, axes) = case(64);
    let flag = Flag::new();
    flag.set();
    for ev in [Evaluator::cpu(), Evaluator::reference()] {
        let r = cancel::with(&flag, || ev.evaluate(&part, &g, &axes));
        assert!(matches!(r, Err(Error::Interrupted)), "{:?}", ev.choice());
    }
    // The same calls outside the flag's scope run to the end.
    let (surface, _) = Evaluator::cpu().evaluate(&part, &g, &axes).unwrap();
    let opts = AnalyzeOptions::default();
    let report = analyze(&surface, &part, &g, &opts).unwrap();
    let r = cancel::with(&flag, || analyze(&surface, &part, &g, &opts));
    assert!(matches!(r, Err(Error::Interrupted)));
    let vopts = VerifyOptions {
        starts: 2,
        ..Default::default()
    };
    let r = cancel::with(&flag, || {
        verify::verify(&report, &surface, &vopts, &|_, _| {})
    });
    assert!(matches!(r, Err(Error::Interrupted)));
    assert_eq!(Error::Interrupted.to_string(), "interrupted");
}

#[test]
fn a_flag_set_while_evaluating_stops_it_promptly() {
    // The reference path: ~2 M cells/s, so this grid takes seconds uninterrupted.
    let (part, g, axes) = case(4096);
    let flag = Flag::new();
    let setter = {
        let flag = flag.clone();
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(100));
            flag.set();
            Instant::now()
        })
    };
    let r = cancel::with(&flag, || Evaluator::reference().evaluate(&part, &g, &axes));
    let latency = setter.join().unwrap().elapsed();
    assert!(matches!(r, Err(Error::Interrupted)));
    // Uninterrupted the evaluation takes 3-8 s; a row takes a few milliseconds, but the
    // tests beside this one share the cores, so the bound leaves room for the scheduler
    // (the Python suite measures the latency itself, alone).
    assert!(latency < Duration::from_secs(2), "{latency:?}");
}
