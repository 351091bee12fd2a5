//! Searches bundled parts and symmetric finger spacings for a gripper whose deepest basin is
//! not a V-bottom and that Algorithm 1 repairs (a development aid for choosing examples).
use formcage::design::adjust::{adjust, AdjustOptions};
use formcage::pipeline;
use formcage::{Evaluator, Origin};

fn main() {
    let ev = Evaluator::cpu();
    for name in ["triangle", "five_edge", "convex39", "concave", "rectangle"] {
        let (part, g0) = pipeline::bundled_part(name, Origin::Centroid).unwrap();
        let rho = part.radius();
        for k in 1..=9 {
            let l = rho * k as f64 / 10.0;
            for (tag, f) in [("sym", [-l, l, -l, l]), ("off", [-l, l, -0.5 * l, 1.2 * l])] {
                let g = g0.with(Some(f), None, None).unwrap();
                let opts = AdjustOptions {
                    nx: 128,
                    ntheta: 180,
                    max_steps: 30,
                    ..Default::default()
                };
                let (rep, _, _) = adjust(&ev, &part, &g, &opts, None).unwrap();
                let init = rep
                    .initial
                    .as_ref()
                    .map(|b| format!("{} fc={}", b.bottom, b.form_closure))
                    .unwrap_or("none".into());
                println!(
                    "{name} {tag} l={l:.3} fingers={f:?}: {init} -> {} steps: {}",
                    rep.steps.len(),
                    rep.outcome
                );
            }
        }
    }
}
