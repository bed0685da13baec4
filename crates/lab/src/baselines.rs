//! What an optimum is held against: the base shapes' CFD rows at its angle.

use std::collections::BTreeSet;

use glidewright_cfd::table::DataRow;
use glidewright_design::{tube_violation, Tube};
use glidewright_hull::ShapeSpace;

/// The best L/D by CFD among the converged base-shape rows at `aoa` that `keep` accepts, with
/// the shape's name (a rising glide's best below zero AoA is its most negative).
pub fn best_base_ld(rows: &[DataRow], aoa: f64, keep: impl Fn(&DataRow) -> bool) -> Option<(f64, String)> {
    let sign = if aoa < 0.0 { -1.0 } else { 1.0 };
    rows.iter()
        .filter(|r| r.source == "base" && r.converged && (r.aoa_deg - aoa).abs() < 1e-6 && keep(r))
        .map(|r| (r.cl / r.cd, r.shape_id.trim_start_matches("base-").to_string()))
        .max_by(|a, b| (sign * a.0).total_cmp(&(sign * b.0)))
}

/// The base shapes among `rows` whose hulls hold the default hardware tube, as every optimum
/// must: the fair base shapes to beat. Most do not (the winged ones are too thin).
pub fn tube_holders(rows: &[DataRow]) -> BTreeSet<String> {
    let space = ShapeSpace::default();
    let mut seen = BTreeSet::new();
    let mut holders = BTreeSet::new();
    for r in rows.iter().filter(|r| r.source == "base") {
        if seen.insert(r.shape_id.as_str())
            && tube_violation(space.deform_unchecked(&r.params).positions.as_flattened(), &Tube::default()) == 0.0
        {
            holders.insert(r.shape_id.clone());
        }
    }
    holders
}

/// What an optimum at one angle is held against: the torpedo, the best base shape, and the
/// best base shape that holds the tube, each by CFD L/D with its name.
pub struct Baselines {
    /// The Myring torpedo's L/D.
    pub torpedo: Option<(f64, String)>,
    /// The best base shape's.
    pub best: Option<(f64, String)>,
    /// The best of those that hold the tube.
    pub best_holding_tube: Option<(f64, String)>,
}

impl Baselines {
    /// The baselines at `aoa` among `rows`; `holders` from [`tube_holders`].
    pub fn at(rows: &[DataRow], holders: &BTreeSet<String>, aoa: f64) -> Baselines {
        Baselines {
            torpedo: best_base_ld(rows, aoa, |r| r.shape_id == "base-myring_torpedo"),
            best: best_base_ld(rows, aoa, |_| true),
            best_holding_tube: best_base_ld(rows, aoa, |r| holders.contains(&r.shape_id)),
        }
    }

    /// The table cells `torpedo | best | best holding the tube` for an optimum of CFD L/D `cfd`.
    pub fn cells(&self, cfd: f64) -> String {
        format!(
            "{} | {} | {}",
            ratio_to(cfd, &self.torpedo, false),
            ratio_to(cfd, &self.best, true),
            ratio_to(cfd, &self.best_holding_tube, true)
        )
    }
}

/// A ratio of CFD L/D to a baseline's, or why there is none (at zero lift a ratio says nothing).
fn ratio_to(cfd: f64, base: &Option<(f64, String)>, named: bool) -> String {
    match base {
        None => "no CFD row at this angle".into(),
        Some((b, n)) if b.abs() < 0.1 => format!("{n} L/D {b:.3}"),
        Some((b, n)) if named => format!("{:.2}x ({n})", cfd / b),
        Some((b, _)) => format!("{:.2}x", cfd / b),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped_rows() -> Vec<DataRow> {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/dataset/cfd.csv");
        glidewright_cfd::table::read_rows(std::path::Path::new(path)).unwrap()
    }

    #[test]
    fn the_fair_rivals_hold_the_tube_and_a_rising_glide_takes_the_most_negative() {
        let rows = shipped_rows();
        let holders = tube_holders(&rows);
        for holder in ["base-sea_turtle", "base-ocean_sunfish", "base-boxfish", "base-cuttlefish"] {
            assert!(holders.contains(holder), "{holder} holds the tube: {holders:?}");
        }
        assert!(!holders.contains("base-flying_wing"), "a thin wing holds no 0.11 m tube");

        let down = Baselines::at(&rows, &holders, 5.0);
        let (best, name) = down.best.clone().unwrap();
        let (rival, rival_name) = down.best_holding_tube.clone().unwrap();
        assert!(best >= rival && holders.contains(&format!("base-{rival_name}")), "{name} {best} {rival_name} {rival}");
        let (up, _) = best_base_ld(&rows, -15.0, |_| true).unwrap();
        let all_up = rows.iter().filter(|r| r.source == "base" && r.converged && r.aoa_deg == -15.0);
        assert!(all_up.map(|r| r.cl / r.cd).all(|ld| up <= ld), "the best rising glide is the most negative");
        assert!(down.cells(2.0 * best).contains("2.00x (") && down.cells(0.0).contains("0.00x"));
    }
}
