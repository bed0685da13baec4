//! Share links: a design and its AoA in a URL fragment, versioned and checksummed.
//!
//! The fragment is `g1` followed by base64url (no padding) of:
//!
//! | bytes | field |
//! |---|---|
//! | 1 | link format version (1) |
//! | 1 | design-vector layout version |
//! | 1 | kind: 0 = design vector, 1 = barycentric weights over the shipped base shapes |
//! | 8 | AoA (deg), f64 little-endian |
//! | 1 | n, the number of values |
//! | 8 n | the values, f64 little-endian |
//! | 4 | FNV-1a 32 of every byte before it, little-endian |
//!
//! Designs inside the hull (base shapes, morphs, optima) travel as their 20 weights (about 240
//! characters); others as their 95 parameters (about 1000). Values are f64, so a link
//! reproduces the design bit for bit.

use base64::engine::general_purpose::URL_SAFE_NO_PAD;
use base64::Engine as _;
use glidewright_hull::{ConvexHull, DesignError, LAYOUT_VERSION, PARAMS};

/// The link's format version.
const LINK_VERSION: u8 = 1;
/// What every link starts with: the format's name and version, readable in the address bar.
const PREFIX: &str = "g1";

/// A design as a link carries it.
#[derive(Clone, Debug, PartialEq)]
pub struct DesignLink {
    /// The design.
    pub design: LinkedDesign,
    /// Angle of attack (deg).
    pub aoa_deg: f64,
}

/// How the design is given.
#[derive(Clone, Debug, PartialEq)]
pub enum LinkedDesign {
    /// A design vector of the current layout.
    Params(Vec<f64>),
    /// Barycentric weights over the shipped base shapes (library order).
    Weights(Vec<f64>),
}

/// Why a link was refused (the page then shows the default design and says this).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LinkError {
    /// Not a Glidewright link at all.
    #[error("this link does not hold a Glidewright design")]
    Foreign,
    /// Damaged in transit: bad characters, wrong length or checksum.
    #[error("this design link is damaged (it was cut short or altered)")]
    Corrupted,
    /// Made by another version of Glidewright.
    #[error("this design link is from another version of Glidewright (link format {link}, design layout {layout})")]
    Version {
        /// The link's format version.
        link: u8,
        /// Its design-vector layout version.
        layout: u8,
    },
    /// Well-formed, but the numbers are not a design.
    #[error("this design link holds no usable design: {0}")]
    Design(String),
}

fn fnv32(bytes: &[u8]) -> u32 {
    bytes.iter().fold(0x811c_9dc5u32, |h, &b| (h ^ b as u32).wrapping_mul(0x0100_0193))
}

/// The fragment (without `#`) for `link`.
pub fn encode_link(link: &DesignLink) -> String {
    let (kind, values) = match &link.design {
        LinkedDesign::Params(p) => (0u8, p),
        LinkedDesign::Weights(w) => (1u8, w),
    };
    let mut bytes = vec![LINK_VERSION, LAYOUT_VERSION as u8, kind];
    bytes.extend(link.aoa_deg.to_le_bytes());
    bytes.push(values.len() as u8);
    for v in values {
        bytes.extend(v.to_le_bytes());
    }
    bytes.extend(fnv32(&bytes).to_le_bytes());
    format!("{PREFIX}{}", URL_SAFE_NO_PAD.encode(bytes))
}

/// Reads a fragment (with or without `#`); `shapes` is the number of base shapes weights
/// must match.
pub fn decode_link(fragment: &str, shapes: usize) -> Result<DesignLink, LinkError> {
    let body = fragment.trim_start_matches('#').strip_prefix(PREFIX).ok_or(LinkError::Foreign)?;
    let bytes = URL_SAFE_NO_PAD.decode(body).map_err(|_| LinkError::Corrupted)?;
    if bytes.len() < 3 + 8 + 1 + 4 {
        return Err(LinkError::Corrupted);
    }
    let (data, sum) = bytes.split_at(bytes.len() - 4);
    if fnv32(data).to_le_bytes() != sum {
        return Err(LinkError::Corrupted);
    }
    if data[0] != LINK_VERSION || data[1] as u32 != LAYOUT_VERSION {
        return Err(LinkError::Version { link: data[0], layout: data[1] });
    }
    let aoa_deg = f64::from_le_bytes(data[3..11].try_into().expect("8 bytes"));
    let n = data[11] as usize;
    if data.len() != 12 + 8 * n {
        return Err(LinkError::Corrupted);
    }
    let values: Vec<f64> =
        data[12..].chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect();
    if !aoa_deg.is_finite() || values.iter().any(|v| !v.is_finite()) {
        return Err(LinkError::Design("a value is not a finite number".into()));
    }
    let design = match data[2] {
        0 if n == PARAMS => LinkedDesign::Params(values),
        0 => return Err(LinkError::Design(DesignError::Length { got: n, want: PARAMS }.to_string())),
        1 if ConvexHull::are_weights(&values, shapes) => LinkedDesign::Weights(values),
        1 => {
            return Err(LinkError::Design(format!(
                "{n} weights for {shapes} base shapes, a negative weight, or a sum that is zero or overflows"
            )))
        }
        k => return Err(LinkError::Design(format!("unknown design kind {k}"))),
    };
    Ok(DesignLink { design, aoa_deg })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn weights() -> DesignLink {
        DesignLink { design: LinkedDesign::Weights((0..20).map(|i| 0.01 + i as f64 / 7.0).collect()), aoa_deg: 9.25 }
    }

    #[test]
    fn links_round_trip_bit_for_bit() {
        for link in [
            weights(),
            DesignLink {
                design: LinkedDesign::Params((0..PARAMS).map(|i| (i as f64).sin() * 0.01).collect()),
                aoa_deg: -3.0,
            },
        ] {
            let text = encode_link(&link);
            assert!(text.starts_with("g1") && text.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_'));
            assert_eq!(decode_link(&format!("#{text}"), 20).unwrap(), link);
        }
        assert!(encode_link(&weights()).len() < 260);
    }

    #[test]
    fn damaged_foreign_and_other_version_links_are_refused() {
        let text = encode_link(&weights());
        assert_eq!(decode_link("#section-2", 20), Err(LinkError::Foreign));
        assert_eq!(decode_link(&text[..text.len() - 5], 20), Err(LinkError::Corrupted));
        assert_eq!(decode_link(&format!("{text}!"), 20), Err(LinkError::Corrupted));
        // One character changed anywhere is caught by the checksum (or the decoder).
        for i in 2..text.len() {
            let mut t = text.clone().into_bytes();
            t[i] = if t[i] == b'A' { b'B' } else { b'A' };
            assert!(decode_link(std::str::from_utf8(&t).unwrap(), 20).is_err(), "change at {i} accepted");
        }
        let mut bytes = URL_SAFE_NO_PAD.decode(&text[2..]).unwrap();
        bytes[0] = 9;
        let n = bytes.len();
        let sum = fnv32(&bytes[..n - 4]).to_le_bytes();
        bytes[n - 4..].copy_from_slice(&sum);
        let future = format!("g1{}", URL_SAFE_NO_PAD.encode(&bytes));
        assert!(matches!(decode_link(&future, 20), Err(LinkError::Version { link: 9, .. })));
        assert!(matches!(decode_link(&text, 19), Err(LinkError::Design(_))));
    }

    #[test]
    fn a_crafted_link_whose_weights_sum_to_infinity_is_refused() {
        let huge = DesignLink { design: LinkedDesign::Weights(vec![1e308; 20]), aoa_deg: 0.0 };
        assert!(matches!(decode_link(&encode_link(&huge), 20), Err(LinkError::Design(_))));
    }
}
