//! `glidewright eval`'s cost per line on the shipped model: lines of random points of the
//! design space (Dirichlet blends of the base shapes) and of the base shapes themselves,
//! answered one after another as the stream does, with the hull's validity check in each. The
//! figure issue "nothing a user types can crash it" asks for: at least 1,000 lines/s.
//! Prints, asserts nothing. Run: `cargo bench -p glidewright-design --bench eval`.
use std::time::Instant;

use glidewright_design::Evaluator;
use glidewright_hull::Library;
use glidewright_surrogate::Surrogate;

fn main() {
    let models = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
    let json = std::fs::read_to_string(format!("{models}surrogate.json")).expect("a shipped model");
    let weights = std::fs::read(format!("{models}surrogate.safetensors")).expect("a shipped model");
    let surrogate = Surrogate::from_bytes(&json, &weights).expect("the shipped model loads");
    let library = Library::shipped().expect("the shipped library");
    // A fixed xorshift stream, so every run answers the same lines.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let line = |params: &[f64], aoa: f64| format!("{{\"params\": {params:?}, \"aoa_deg\": {aoa}}}").into_bytes();
    let mut blends = Vec::new();
    for _ in 0..500 {
        let w: Vec<f64> = library.shapes.iter().map(|_| -uniform().max(1e-12).ln()).collect();
        let total: f64 = w.iter().sum();
        let params: Vec<f64> = (0..library.shapes[0].params.len())
            .map(|k| library.shapes.iter().zip(&w).map(|(s, w)| w / total * s.params[k]).sum())
            .collect();
        blends.push(line(&params, -10.0 + 25.0 * uniform()));
    }
    let bases: Vec<Vec<u8>> = library.shapes.iter().map(|s| line(&s.params, 5.0)).collect();
    let mut evaluator = Evaluator::new(false);
    for (name, lines) in [("random hull points", &blends), ("base shapes", &bases)] {
        // One pass to warm up, then three timed.
        let mut valid = 0;
        for l in lines.iter() {
            valid += usize::from(evaluator.answer_line(&surrogate, l).expect("answers").valid);
        }
        let started = Instant::now();
        for _ in 0..3 {
            for l in lines.iter() {
                std::hint::black_box(evaluator.answer_line(&surrogate, l).expect("answers"));
            }
        }
        let per_line = started.elapsed().as_secs_f64() / (3 * lines.len()) as f64;
        println!(
            "{name}: {} lines ({valid} valid hulls): {:.3} ms a line, {:.0} lines/s",
            lines.len(),
            per_line * 1e3,
            1.0 / per_line
        );
    }
}
