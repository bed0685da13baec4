//! Two runs of the same hull side by side: what a change of solver settings (a warm start, a
//! mesh level, another model) did to the iterations it took and to the coefficients. The
//! iteration counts are the machine-independent cost; seconds are shown beside them, but they
//! move with whatever else shares the cores.

use std::fmt::Write as _;

use crate::run::{AngleOutcome, HullRun};

/// One angle solved in both runs.
#[derive(Clone, Debug, PartialEq)]
pub struct AngleComparison {
    /// Angle of attack (deg).
    pub aoa_deg: f64,
    /// Iterations of the base run and of the new one.
    pub iterations: [usize; 2],
    /// Cd of each.
    pub cd: [f64; 2],
    /// Cl of each.
    pub cl: [f64; 2],
    /// Whether each settled.
    pub converged: [bool; 2],
}

impl AngleComparison {
    /// The new run's Cd against the base's (%).
    pub fn cd_change(&self) -> f64 {
        100.0 * (self.cd[1] / self.cd[0] - 1.0)
    }

    /// The new run's Cl against the base's, on the scale |Cl| + |Cd| (%), so a lift near zero
    /// is judged as the settling rule judges it.
    pub fn cl_change(&self) -> f64 {
        100.0 * (self.cl[1] - self.cl[0]) / (self.cl[0].abs() + self.cd[0].abs())
    }
}

/// The angles both runs solved, in the base run's order.
pub fn compare(base: &HullRun, new: &HullRun) -> Vec<AngleComparison> {
    base.angles
        .iter()
        .filter_map(AngleOutcome::solved)
        .filter_map(|a| {
            let b =
                new.angles.iter().filter_map(AngleOutcome::solved).find(|b| (b.aoa_deg - a.aoa_deg).abs() < 1e-9)?;
            Some(AngleComparison {
                aoa_deg: a.aoa_deg,
                iterations: [a.iterations, b.iterations],
                cd: [a.cd, b.cd],
                cl: [a.cl, b.cl],
                converged: [a.converged, b.converged],
            })
        })
        .collect()
}

/// Markdown: a row per hull and angle, then each hull's totals (`runs`: a name and its two runs).
pub fn table(names: [&str; 2], runs: &[(String, HullRun, HullRun)]) -> String {
    let [a, b] = names;
    let mut t = format!(
        "| hull | AoA | iterations {a} / {b} | Cd {a} / {b} | Cd change | Cl {a} / {b} | Cl change (of abs Cl + Cd) | settled |\n\
         |---|---|---|---|---|---|---|---|\n"
    );
    let mut totals = String::new();
    let (mut worst_cd, mut worst_cl, mut all) = (0.0f64, 0.0f64, [0usize; 2]);
    for (hull, base, new) in runs {
        let rows = compare(base, new);
        for r in &rows {
            let settled = match r.converged {
                [true, true] => "both",
                [true, false] => "base only",
                [false, true] => "new only",
                [false, false] => "neither",
            };
            let _ = writeln!(
                t,
                "| {hull} | {} | {} / {} | {:.4} / {:.4} | {:+.2} % | {:.4} / {:.4} | {:+.2} % | {settled} |",
                r.aoa_deg,
                r.iterations[0],
                r.iterations[1],
                r.cd[0],
                r.cd[1],
                r.cd_change(),
                r.cl[0],
                r.cl[1],
                r.cl_change()
            );
            worst_cd = worst_cd.max(r.cd_change().abs());
            worst_cl = worst_cl.max(r.cl_change().abs());
        }
        let its = |k: usize| rows.iter().map(|r| r.iterations[k]).sum::<usize>();
        all[0] += its(0);
        all[1] += its(1);
        let solve = |r: &HullRun| r.seconds - r.mesh_seconds;
        let _ = writeln!(
            totals,
            "- {hull}: {} / {} iterations over {} angles ({:.2}x), solving {:.0} / {:.0} s, {} / {} cells",
            its(0),
            its(1),
            rows.len(),
            its(0) as f64 / its(1).max(1) as f64,
            solve(base),
            solve(new),
            base.cells,
            new.cells
        );
    }
    let _ = writeln!(
        t,
        "\n{totals}- all: {} / {} iterations ({:.2}x); the largest change: Cd {worst_cd:.2} %, Cl {worst_cl:.2} %",
        all[0],
        all[1],
        all[0] as f64 / all[1].max(1) as f64
    );
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::AngleResult;

    fn run(angles: &[(f64, usize, f64, f64)]) -> HullRun {
        let text = r#"{"flow":{"rho":1025,"nu":1.05e-6,"speed":0.25},"re":2.6e5,
            "references":{"area":0.07,"length":1.1,"moment_centre":[0,0,0]},"mesh_level":"fine","cells":1000,
            "iterations":300,"turbulence":"kOmegaSST","openfoam_version":"v1912","mesh_seconds":10,"seconds":110,
            "angles":[]}"#;
        let mut r: HullRun = serde_json::from_str(text).unwrap();
        r.angles = angles
            .iter()
            .map(|&(aoa_deg, iterations, cd, cl)| {
                AngleOutcome::Solved(AngleResult {
                    aoa_deg,
                    cd,
                    cl,
                    cm: 0.0,
                    cd_std: 0.0,
                    cl_std: 0.0,
                    cm_std: 0.0,
                    iterations,
                    converged: true,
                    retried: false,
                    warm_start: false,
                    residuals: Default::default(),
                    y_plus: None,
                    transition: None,
                })
            })
            .collect();
        r
    }

    #[test]
    fn compares_the_angles_both_runs_solved() {
        let base = run(&[(0.0, 100, 0.10, 0.30), (5.0, 120, 0.20, 0.60)]);
        let new = run(&[(5.0, 60, 0.202, 0.60), (10.0, 60, 0.3, 1.0)]);
        let rows = compare(&base, &new);
        assert_eq!(rows.len(), 1, "only 5 deg is in both");
        assert_eq!(rows[0].iterations, [120, 60]);
        assert!((rows[0].cd_change() - 1.0).abs() < 1e-9);
        let t = table(["cold", "warm"], &[("h".into(), base, new)]);
        assert!(t.contains("| h | 5 | 120 / 60 |"), "{t}");
        assert!(t.contains("120 / 60 iterations over 1 angles (2.00x)"), "{t}");
    }
}
