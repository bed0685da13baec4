//! Arbitrary text as a share link's fragment (the page's address bar). Nothing may panic, and a
//! link that decodes encodes to one that decodes the same.

#![no_main]

use glidewright_design::{decode_link, encode_link};
use libfuzzer_sys::fuzz_target;

/// The shipped library's base shapes.
const SHAPES: usize = 20;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(link) = decode_link(text, SHAPES) else { return };
    assert_eq!(decode_link(&encode_link(&link), SHAPES).expect("a decoded link encodes back"), link);
});
