//! Arbitrary bytes as a line of `glidewright eval`'s stream. Nothing may panic, and a line that
//! parses holds finite numbers only (JSON has no others).

#![no_main]

use glidewright_design::EvalQuery;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(query) = EvalQuery::parse(data) else { return };
    assert!(query.aoa_deg.is_finite() && query.params.iter().all(|p| p.is_finite()));
});
