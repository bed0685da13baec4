//! Reading OpenFOAM's output: forceCoeffs' `coefficient.dat` and the solver log's residuals.

use std::collections::BTreeMap;

/// One row of `coefficient.dat`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    /// Iteration.
    pub time: f64,
    /// Drag coefficient.
    pub cd: f64,
    /// Lift coefficient.
    pub cl: f64,
    /// Pitching moment coefficient.
    pub cm: f64,
}

/// Parses `coefficient.dat` (v1912: `# Time Cd Cs Cl CmRoll CmPitch CmYaw ...`, tab-separated,
/// `#` comments). Columns are found by the header, not by position.
pub fn parse_coefficients(text: &str) -> Result<Vec<Row>, String> {
    let mut columns: Option<(usize, usize, usize)> = None;
    let mut rows = Vec::new();
    for line in text.lines() {
        let trimmed = line.trim();
        if let Some(header) = trimmed.strip_prefix('#') {
            let names: Vec<&str> = header.split_whitespace().collect();
            let find = |n: &str| names.iter().position(|&c| c == n);
            if let (Some(0), Some(cd), Some(cl), Some(cm)) = (find("Time"), find("Cd"), find("Cl"), find("CmPitch")) {
                columns = Some((cd, cl, cm));
            }
            continue;
        }
        if trimmed.is_empty() {
            continue;
        }
        let (cd, cl, cm) = columns.ok_or("coefficient.dat has no header with Time, Cd, Cl, CmPitch")?;
        let v: Vec<f64> = trimmed.split_whitespace().map(|x| x.parse::<f64>().unwrap_or(f64::NAN)).collect();
        if v.len() <= cd.max(cl).max(cm) {
            return Err(format!("short line in coefficient.dat: '{trimmed}'"));
        }
        rows.push(Row { time: v[0], cd: v[cd], cl: v[cl], cm: v[cm] });
    }
    Ok(rows)
}

/// Mean and standard deviation over a window.
pub fn mean_std(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = values.clone().count().max(1) as f64;
    let mean = values.clone().sum::<f64>() / n;
    let var = values.map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// When a steady run counts as settled: the means of the two halves of the last `window`
/// iterations agree within `tolerance` (relative to |Cd| for Cd, to |Cl| + |Cd| for Cl, so a
/// lift near zero is judged on the scale of L/D), from iteration `min_iterations` on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settling {
    /// No stop before this many iterations.
    pub min_iterations: usize,
    /// Iterations averaged for the result.
    pub window: usize,
    /// Allowed difference of the half-window means.
    pub tolerance: f64,
}

impl Default for Settling {
    fn default() -> Self {
        Settling { min_iterations: 80, window: 60, tolerance: 0.002 }
    }
}

impl Settling {
    /// The first iteration count `n` at which `rows[..n]` is settled, if any.
    pub fn settled_at(&self, rows: &[Row]) -> Option<usize> {
        let w = self.window.max(2);
        (self.min_iterations.max(w)..=rows.len()).find(|&n| {
            let (a, b) = rows[n - w..n].split_at(w / 2);
            let mean = |r: &[Row], f: fn(&Row) -> f64| r.iter().map(f).sum::<f64>() / r.len() as f64;
            let (cd_a, cd_b) = (mean(a, |r| r.cd), mean(b, |r| r.cd));
            let (cl_a, cl_b) = (mean(a, |r| r.cl), mean(b, |r| r.cl));
            let finite = [cd_a, cd_b, cl_a, cl_b].iter().all(|v| v.is_finite());
            finite
                && (cd_a - cd_b).abs() <= self.tolerance * cd_b.abs()
                && (cl_a - cl_b).abs() <= self.tolerance * (cl_b.abs() + cd_b.abs())
        })
    }
}

/// The last row of `patch` in the `yPlus` function object's `yPlus.dat`
/// (`# Time patch min max average`, tab-separated).
pub fn parse_y_plus(text: &str, patch: &str) -> Option<crate::YPlus> {
    text.lines().rev().filter(|l| !l.trim_start().starts_with('#')).find_map(|line| {
        let v: Vec<&str> = line.split_whitespace().collect();
        if v.len() < 5 || v[1] != patch {
            return None;
        }
        let n = |i: usize| v[i].parse::<f64>().ok();
        Some(crate::YPlus { min: n(2)?, max: n(3)?, mean: n(4)?, under_one: None })
    })
}

/// The numeric rows of a raw surface file (the `surfaces` function object's `raw` format:
/// `#` comments, then `x y z` and the field's components per face); a row that does not parse
/// whole is skipped.
pub fn raw_rows(text: &str) -> impl Iterator<Item = Vec<f64>> + '_ {
    text.lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .filter_map(|l| l.split_whitespace().map(|x| x.parse().ok()).collect::<Option<Vec<f64>>>())
}

/// Rows `x y z value` of a raw surface file of a scalar field.
pub fn parse_raw_scalars(text: &str) -> Vec<([f64; 3], f64)> {
    raw_rows(text)
        .filter(|v| v.len() == 4 && v.iter().all(|x| x.is_finite()))
        .map(|v| ([v[0], v[1], v[2]], v[3]))
        .collect()
}

/// Where the transition model's boundary layer turns turbulent, from the intermittency on the
/// hull's faces (`faces`: centre and wall intermittency; the half hull, y >= 0, nose at -x).
/// Along the upper and lower meridian (faces within 2 % of the length of the symmetry plane,
/// above and below the hull's mid-height), the first place, as a fraction of the length from
/// the nose, where the intermittency passes 0.5 behind the laminar layer's start; `None` on a
/// meridian laminar to the tail.
pub fn transition_line(faces: &[([f64; 3], f64)]) -> Option<crate::TransitionLine> {
    let bound = |i: usize, f: fn(f64, f64) -> f64, start: f64| faces.iter().map(|(c, _)| c[i]).fold(start, f);
    let (x0, x1) = (bound(0, f64::min, f64::INFINITY), bound(0, f64::max, f64::NEG_INFINITY));
    let z_mid = 0.5 * (bound(2, f64::min, f64::INFINITY) + bound(2, f64::max, f64::NEG_INFINITY));
    let length = x1 - x0;
    // Also refuses a NaN length.
    if length.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let onset = |upper: bool| {
        let mut line: Vec<&([f64; 3], f64)> =
            faces.iter().filter(|(c, _)| c[1] < 0.02 * length && (c[2] > z_mid) == upper).collect();
        line.sort_by(|a, b| a.0[0].total_cmp(&b.0[0]));
        // The stagnation region's faces keep the freestream's intermittency until a layer
        // forms: turbulent faces there count only if the layer never turns laminar.
        let laminar_from = line.iter().position(|(_, g)| *g <= 0.5);
        match laminar_from {
            Some(i) => line[i..].iter().find(|(_, g)| *g > 0.5).map(|(c, _)| (c[0] - x0) / length),
            None => line.first().map(|(c, _)| (c[0] - x0) / length),
        }
    };
    let turbulent = faces.iter().filter(|(_, g)| *g > 0.5).count() as f64 / faces.len() as f64;
    Some(crate::TransitionLine { upper: onset(true), lower: onset(false), turbulent_faces: turbulent })
}

/// The last initial residual of each solved field in a simpleFoam log
/// (`smoothSolver:  Solving for Ux, Initial residual = 0.01, ...`).
pub fn final_residuals(log: &str) -> BTreeMap<String, f64> {
    let mut out = BTreeMap::new();
    for line in log.lines() {
        let Some(rest) = line.split("Solving for ").nth(1) else { continue };
        let mut parts = rest.split(',');
        let (Some(field), Some(res)) = (parts.next(), parts.next()) else { continue };
        if let Some(v) = res.split('=').nth(1).and_then(|v| v.trim().parse::<f64>().ok()) {
            out.insert(field.trim().to_string(), v);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_v1912_coefficients_and_residuals() {
        let text = "# Force coefficients\n# dragDir : (1 0 0)\n# Time\tCd\tCs\tCl\tCmRoll\tCmPitch\tCmYaw\tCd(f)\n\
                    1\t0.5\t0\t0.1\t0\t-0.02\t0\t0.25\n2\t0.4\t0\t0.2\t0\t-0.03\t0\t0.2\n";
        let rows = parse_coefficients(text).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!((rows[1].cd, rows[1].cl, rows[1].cm), (0.4, 0.2, -0.03));
        let (m, s) = mean_std(rows.iter().map(|r| r.cd));
        assert!((m - 0.45).abs() < 1e-12 && (s - 0.05).abs() < 1e-12);
        assert!(parse_coefficients("1 2 3\n").is_err());
        let log = "smoothSolver:  Solving for Ux, Initial residual = 0.5, Final residual = 0.01, No Iterations 2\n\
                   GAMG:  Solving for p, Initial residual = 1e-3, Final residual = 1e-4, No Iterations 5\n\
                   smoothSolver:  Solving for Ux, Initial residual = 0.02, Final residual = 0.001, No Iterations 2\n";
        let r = final_residuals(log);
        assert_eq!(r["Ux"], 0.02);
        assert_eq!(r["p"], 1e-3);
    }

    #[test]
    fn reads_the_hulls_last_y_plus_row() {
        let text = "# y+ ()\n# Time\tpatch\tmin\tmax\taverage\n100\thull\t0.2\t3.5\t1.1\n207\tfin\t0.1\t1\t0.5\n207\thull\t0.3\t2.5\t0.9\n";
        assert_eq!(parse_y_plus(text, "hull"), Some(crate::YPlus { min: 0.3, max: 2.5, mean: 0.9, under_one: None }));
        assert_eq!(parse_y_plus(text, "wing"), None);
        assert_eq!(parse_y_plus("207\thull\tnan?\t1\t1\n", "hull"), None);
    }

    #[test]
    fn the_transition_line_is_where_the_intermittency_first_passes_a_half() {
        // A 1 m hull from x = 0: the upper side turns turbulent at 0.6 (behind a stagnation
        // face that keeps the freestream's 1), the lower stays laminar.
        let mut faces = Vec::new();
        for i in 0..=10 {
            let x = i as f64 / 10.0;
            faces.push(([x, 0.001, 0.1], if x >= 0.6 || i == 0 { 0.98 } else { 0.02 }));
            faces.push(([x, 0.001, -0.1], 0.03));
            faces.push(([x, 0.1, 0.0], 1.0)); // off the meridian
        }
        let t = transition_line(&faces).unwrap();
        assert_eq!(t.upper, Some(0.6));
        assert_eq!(t.lower, None);
        assert!((t.turbulent_faces - 17.0 / 33.0).abs() < 1e-12);
        assert_eq!(parse_raw_scalars("# x y z gammaInt\n0.5 0 0.1 0.02\n1 2\n"), vec![([0.5, 0.0, 0.1], 0.02)]);
        assert_eq!(transition_line(&[]), None);
    }

    #[test]
    fn settling_waits_for_the_half_windows_to_agree() {
        // Decays towards cd 0.1, cl 0.5 as 0.9^n: settled once 0.9^n is small enough.
        let rows: Vec<Row> = (0..400)
            .map(|n| {
                let e = 0.9f64.powi(n);
                Row { time: n as f64 + 1.0, cd: 0.1 + 0.05 * e, cl: 0.5 - 0.2 * e, cm: 0.0 }
            })
            .collect();
        let s = Settling::default();
        let n = s.settled_at(&rows).expect("settles");
        assert!(n >= s.min_iterations && n < 200, "settled at {n}");
        assert!(s.settled_at(&rows[..n - 1]).is_none());
        // A steady drift never settles.
        let drifting: Vec<Row> =
            (0..400).map(|n| Row { time: n as f64, cd: 0.1 + 1e-4 * n as f64, cl: 0.3, cm: 0.0 }).collect();
        assert_eq!(s.settled_at(&drifting), None);
        let mut blown = rows.clone();
        blown[150].cd = f64::NAN;
        assert!(s.settled_at(&blown[..160]).is_none_or(|n| n < 150));
    }
}
