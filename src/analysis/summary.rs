//! The report's human summary: what `analyze` prints and `Report::summary` returns.

use super::schema::Report;

impl Report {
    /// A short human summary.
    pub fn summary(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{} basin(s) on a {} x {} grid (persistence tolerance {:.3e}; {} grid minima dropped)",
            self.basins.len(),
            self.grid.nx(),
            self.grid.ntheta(),
            self.persistence_tolerance,
            self.dropped_minima
        );
        for (k, b) in self.basins.iter().enumerate() {
            let shafts: usize = b
                .form_closure
                .contacts
                .iter()
                .filter(|c| c.kind == super::closure::ContactKind::Shaft)
                .map(|c| c.points.len())
                .sum();
            let tips = b
                .form_closure
                .contacts
                .iter()
                .filter(|c| c.kind != super::closure::ContactKind::Shaft)
                .count();
            let reached = b.squeeze.iter().filter(|r| r.reached.is_some()).count();
            let copies = b.squeeze.iter().filter(|r| r.copy).count();
            let copies = if copies > 0 {
                format!(" ({copies} at a copy at its level)")
            } else {
                String::new()
            };
            let _ = writeln!(
                s,
                "  #{k}: min x = {:.6}, theta = {:.4} deg, G = {:.6}; depth {:.6} (capture {:.6}, funnel {:.6}); \
                 bottom {} (least slope {:.3e}); form closure {} (margin {:.2e}; {} tip, {} shaft contact(s)){}; cage {} cells; squeeze {}/{} reached a minimum{}{}{}",
                b.min.x,
                b.min.theta.to_degrees(),
                b.min.g,
                b.depth,
                b.capture_level,
                b.funnel_level,
                b.bottom.name(),
                b.min_slope,
                if b.form_closure.closed { "yes" } else { "no" },
                b.form_closure.margin,
                tips,
                shafts,
                if b.disagreement {
                    " [DISAGREES with the bottom class]"
                } else if b.marginal {
                    " [marginal: at the edge of both tests, not secure]"
                } else {
                    ""
                },
                b.cage.cells,
                reached,
                b.squeeze.len(),
                copies,
                if b.border_escape { "; escapes only through the grid border" } else { "" },
                if b.narrow { "; narrower than the grid" } else { "" },
            );
            if let Some(st) = &b.stepped {
                let _ = writeln!(
                    s,
                    "      stepped Algorithm 2 (dv = {}): level {:.6} after {} steps",
                    st.dv, st.level, st.steps
                );
            }
            if let Some(t) = &b.finger_tolerance {
                let _ = writeln!(s, "      {}", t.summary());
            }
        }
        for n in &self.notes {
            let _ = writeln!(s, "note: {n}");
        }
        s
    }
}
