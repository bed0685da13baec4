//! Where the next CFD rows teach the most: candidate hulls scored by how much the ensemble
//! disagrees on them and how far they are from every shape the data set already has, picked
//! greedily so a batch spreads out (issue "predictions a designer can trust", part 5).
//!
//! The score is the product `spread x distance`: the members' spread of L/D, averaged over
//! the probe angles, says where the model is unsure; the distance to the nearest known design
//! vector says where no data is near. Either alone fails: spread alone piles the batch on one
//! bluff corner the members extrapolate wildly at, distance alone is the farthest-point order
//! the campaign already has. After each pick the picked design counts as known, so the next
//! pick's distance term pushes it elsewhere.

use glidewright_surrogate::{Surrogate, SurrogateError};

/// A hull the acquisition may queue.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// Its manifest id.
    pub id: String,
    /// Where it came from (`morph`, `sample`, `path`, ...).
    pub source: String,
    /// Design vector.
    pub params: Vec<f64>,
}

/// A picked candidate and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Pick {
    /// The candidate.
    pub candidate: Candidate,
    /// Mean over the probe angles of the ensemble's spread of L/D.
    pub spread: f64,
    /// Distance (design-vector norm, m) to the nearest known or earlier-picked design.
    pub distance: f64,
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

/// Up to `count` candidates, best first, for designs `known` already in the data set (or
/// queued), probed at `angles` (deg). `usable` says whether a candidate can be simulated (its
/// hull is valid); it is asked of picks only, in score order, since checking a whole pool of
/// thousands would cost more than the scoring.
pub fn acquire(
    surrogate: &Surrogate,
    candidates: &[Candidate],
    known: &[Vec<f64>],
    angles: &[f64],
    count: usize,
    mut usable: impl FnMut(&Candidate) -> bool,
) -> Result<Vec<Pick>, SurrogateError> {
    if angles.is_empty() {
        return Err(SurrogateError::Metadata("the acquisition needs at least one probe angle".into()));
    }
    let mut spread = Vec::with_capacity(candidates.len());
    for c in candidates {
        let batch: Vec<(&[f64], f64)> = angles.iter().map(|&a| (c.params.as_slice(), a)).collect();
        let p = surrogate.predict(&batch)?;
        spread.push(p.iter().map(|p| p.ld_std).sum::<f64>() / angles.len() as f64);
    }
    let mut nearest: Vec<f64> =
        candidates.iter().map(|c| known.iter().map(|k| distance(&c.params, k)).fold(f64::INFINITY, f64::min)).collect();
    let mut taken = vec![false; candidates.len()];
    let mut picks = Vec::new();
    while picks.len() < count {
        let best = (0..candidates.len())
            .filter(|&i| !taken[i] && nearest[i] > 0.0 && spread[i].is_finite())
            .max_by(|&i, &j| (spread[i] * nearest[i]).total_cmp(&(spread[j] * nearest[j])));
        let Some(i) = best else { break };
        taken[i] = true;
        if !usable(&candidates[i]) {
            continue;
        }
        picks.push(Pick { candidate: candidates[i].clone(), spread: spread[i], distance: nearest[i] });
        for (j, c) in candidates.iter().enumerate() {
            nearest[j] = nearest[j].min(distance(&c.params, &candidates[i].params));
        }
    }
    Ok(picks)
}
