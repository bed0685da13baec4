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
        let v: Vec<f64> = trimmed
            .split_whitespace()
            .map(|x| x.parse::<f64>().unwrap_or(f64::NAN))
            .collect();
        if v.len() <= cd.max(cl).max(cm) {
            return Err(format!("short line in coefficient.dat: '{trimmed}'"));
        }
        rows.push(Row {
            time: v[0],
            cd: v[cd],
            cl: v[cl],
            cm: v[cm],
        });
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
}
