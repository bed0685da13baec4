//! Arbitrary text as a design file (`--design`, the page's "Open design"). Nothing may panic,
//! and a file that reads writes back to one that reads the same.

#![no_main]

use glidewright_design::DesignRecord;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(record) = DesignRecord::from_json(text) else { return };
    let again = DesignRecord::from_json(&record.to_json()).expect("a record that was read writes back readable");
    assert_eq!(again, record);
});
