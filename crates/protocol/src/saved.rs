//! The parameters a glider keeps across a power cycle: the bytes [`Device::saved_image`]
//! hands the firmware on a save command, and that [`Device::load_saved`] takes back at boot.
//!
//! Sets apply at once but live in RAM; only a save writes them to the glider's non-volatile
//! memory (EEPROM or flash), so a wrong value tried at the pool is gone after the next power-up
//! unless someone chose to keep it. The image says which table it was written with (the
//! protocol version and the count) and ends in a CRC-32, so a firmware update that changes the
//! table, or a write cut by a flat battery, boots on the defaults instead of misread values.
//!
//! Layout (little-endian): `b"GWPS"`, the protocol version (u8), the parameter count (u16),
//! every value in table order (f32), CRC-32/ISO-HDLC of everything before it (u32).
//!
//! [`Device::saved_image`]: crate::Device::saved_image
//! [`Device::load_saved`]: crate::Device::load_saved

use alloc::vec::Vec;
use core::fmt;

use crate::frame::CRC;
use crate::params::PARAMS;
use crate::PROTOCOL_VERSION;

/// The image's first four bytes.
pub const SAVED_MAGIC: [u8; 4] = *b"GWPS";
/// Bytes before the values: magic, version, count.
const HEADER: usize = 4 + 1 + 2;

/// The image of `values` (one per entry of [`PARAMS`]).
pub(crate) fn encode(values: &[f32]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER + 4 * values.len() + 4);
    out.extend_from_slice(&SAVED_MAGIC);
    out.push(PROTOCOL_VERSION);
    out.extend_from_slice(&(values.len() as u16).to_le_bytes());
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
    let crc = CRC.checksum(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// The values of an image, if it is whole and of this table; each still to be checked against
/// its range.
pub(crate) fn decode(image: &[u8]) -> Result<Vec<f32>, SavedParamsError> {
    if image.len() < HEADER + 4 || image[..4] != SAVED_MAGIC {
        return Err(SavedParamsError::NotAnImage);
    }
    let (body, crc) = image.split_at(image.len() - 4);
    if CRC.checksum(body).to_le_bytes() != crc {
        return Err(SavedParamsError::Damaged);
    }
    let version = body[4];
    let count = u16::from_le_bytes([body[5], body[6]]) as usize;
    if version != PROTOCOL_VERSION || count != PARAMS.len() {
        return Err(SavedParamsError::OtherTable { protocol_version: version, count });
    }
    if body.len() != HEADER + 4 * count {
        return Err(SavedParamsError::Damaged);
    }
    Ok(body[HEADER..].chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect())
}

/// Why a saved image was not loaded (every parameter keeps its default then).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SavedParamsError {
    /// Empty, too short or without the magic: nothing was ever saved.
    NotAnImage,
    /// The CRC or the length does not match: the write was cut or the memory is worn.
    Damaged,
    /// Written by a firmware with another parameter table.
    OtherTable {
        /// The version it was written with.
        protocol_version: u8,
        /// How many values it holds.
        count: usize,
    },
}

impl fmt::Display for SavedParamsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SavedParamsError::NotAnImage => write!(f, "no saved parameters"),
            SavedParamsError::Damaged => write!(f, "the saved parameters are damaged (CRC or length)"),
            SavedParamsError::OtherTable { protocol_version, count } => write!(
                f,
                "the saved parameters are of another table (protocol {protocol_version}, {count} values; this firmware: \
                 protocol {PROTOCOL_VERSION}, {} values)",
                PARAMS.len()
            ),
        }
    }
}

/// What [`Device::load_saved`](crate::Device::load_saved) took from an image.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SavedLoad {
    /// Parameters set from the image.
    pub loaded: usize,
    /// Indices whose saved value is outside today's range (kept at the default).
    pub refused: Vec<u16>,
}
