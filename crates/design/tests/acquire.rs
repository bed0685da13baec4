//! The acquisition on the shipped model: picks are distinct, never a design the data set
//! has, spread out, and unusable hulls are passed over.

use glidewright_design::acquire::{acquire, Candidate};
use glidewright_hull::Library;
use glidewright_surrogate::Surrogate;

fn shipped() -> Surrogate {
    let models = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
    let json = std::fs::read_to_string(format!("{models}surrogate.json")).unwrap();
    let weights = std::fs::read(format!("{models}surrogate.safetensors")).unwrap();
    Surrogate::from_bytes(&json, &weights).unwrap()
}

#[test]
fn picks_are_new_distinct_spread_out_and_usable() {
    let model = shipped();
    let library = Library::shipped().unwrap();
    let hull = library.hull();
    let known: Vec<Vec<f64>> = library.shapes.iter().map(|s| s.params.clone()).collect();
    // The base shapes themselves (known: never worth a row), and morphs between them, two of
    // them twice over (a near-duplicate pair: the second must lose its distance once the
    // first is picked).
    let mut candidates: Vec<Candidate> = known
        .iter()
        .enumerate()
        .map(|(i, p)| Candidate { id: format!("base-{i}"), source: "base".into(), params: p.clone() })
        .collect();
    for (a, b, k) in hull.morph_ids().into_iter().filter(|(_, _, k)| *k == 4) {
        candidates.push(Candidate { id: format!("m-{a}-{b}"), source: "morph".into(), params: hull.morph(a, b, k) });
        if a == 0 {
            let twin: Vec<f64> = hull.morph(a, b, k).iter().map(|x| x + 1e-7).collect();
            candidates.push(Candidate { id: format!("twin-{a}-{b}"), source: "morph".into(), params: twin });
        }
    }
    let angles = [2.0, 7.0, 12.0];
    let picks = acquire(&model, &candidates, &known, &angles, 8, |_| true).unwrap();
    assert_eq!(picks.len(), 8);
    assert!(picks.iter().all(|p| !p.candidate.id.starts_with("base-")), "a known design was picked");
    let ids: Vec<&str> = picks.iter().map(|p| p.candidate.id.as_str()).collect();
    for p in &picks {
        assert!(p.spread > 0.0 && p.distance > 0.0, "{p:?}");
        if let Some(pair) = p.candidate.id.strip_prefix("twin-") {
            assert!(!ids.contains(&format!("m-{pair}").as_str()), "both of a near-duplicate pair: {ids:?}");
        }
    }
    // Each pick's distance is to the known designs and the picks before it: a batch spreads out.
    for (i, p) in picks.iter().enumerate() {
        let d = |q: &[f64]| q.iter().zip(&p.candidate.params).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt();
        let nearest = known
            .iter()
            .map(|k| d(k))
            .chain(picks[..i].iter().map(|q| d(&q.candidate.params)))
            .fold(f64::INFINITY, f64::min);
        assert!((p.distance - nearest).abs() < 1e-12, "pick {i}: {} vs {nearest}", p.distance);
    }
    // An unusable first choice is asked about, passed over, and the batch is still full.
    let first = picks[0].candidate.id.clone();
    let mut asked = Vec::new();
    let without = acquire(&model, &candidates, &known, &angles, 7, |c| {
        asked.push(c.id.clone());
        c.id != first
    })
    .unwrap();
    assert_eq!(asked[0], first, "usable is asked in score order");
    assert_eq!(asked.len(), 8, "and of picks only, not of the whole pool");
    assert_eq!(without.len(), 7);
    assert!(without.iter().all(|p| p.candidate.id != first));
    assert!(acquire(&model, &candidates, &known, &[], 3, |_| true).is_err(), "no probe angle");
}
