//! Framing: a message becomes a frame body `[version, type, seq (u16 LE), payload.., CRC-32 (LE)]`,
//! COBS-encoded and ended by a 0x00 byte. [`encode_frame`] writes one; [`Decoder`] reads them back
//! out of a byte stream cut anywhere, with garbage in between.

use alloc::vec::Vec;
use core::fmt;

use crate::message::{message_type, EncodeError, Message, PayloadError};
use crate::PROTOCOL_VERSION;

/// The CRC of a frame body: CRC-32/ISO-HDLC (the zlib/Ethernet CRC: polynomial 0x04C11DB7,
/// reflected, init 0xFFFFFFFF, final XOR 0xFFFFFFFF; "123456789" gives 0xCBF43926).
pub const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// Bytes before the payload: version, message type, sequence number.
pub const HEADER_LEN: usize = 4;
/// Bytes of CRC after the payload.
pub const CRC_LEN: usize = 4;
/// The longest frame body (header, payload, CRC) a receiver accepts. Chosen so that its COBS
/// encoding needs a single code byte: 255 encoded bytes, 256 on the wire with the delimiter.
pub const MAX_BODY_LEN: usize = 254;
/// The longest payload a frame carries.
pub const MAX_PAYLOAD_LEN: usize = MAX_BODY_LEN - HEADER_LEN - CRC_LEN;
/// The most bytes a receiver buffers between two delimiters before it drops the frame.
pub const MAX_ENCODED_LEN: usize = MAX_BODY_LEN + 1;

/// A decoded frame: the sender's sequence number and the message.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Frame {
    /// The sender's frame counter (wraps); a resent frame keeps its number. For diagnostics only.
    pub seq: u16,
    /// The message.
    pub message: Message,
}

/// Why bytes between two delimiters are not a frame. The decoder drops them and goes on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum FrameError {
    /// More than [`MAX_ENCODED_LEN`] bytes came without a delimiter; they are dropped up to the
    /// next 0x00.
    TooLong,
    /// The bytes are not valid COBS.
    Cobs,
    /// The body is shorter than a header and a CRC.
    TooShort {
        /// Its length in bytes.
        len: usize,
    },
    /// The CRC does not match: the frame was damaged on the way.
    Crc {
        /// The CRC in the frame.
        received: u32,
        /// The CRC of the bytes received.
        computed: u32,
    },
    /// The frame is of another protocol version (only a Hello of any version is read).
    UnsupportedVersion {
        /// The version in the frame.
        version: u8,
    },
    /// No message has this type byte.
    UnknownMessageType {
        /// The type byte.
        message_type: u8,
    },
    /// The payload does not fit its message type.
    Payload {
        /// The type byte.
        message_type: u8,
        /// What is wrong with it.
        error: PayloadError,
    },
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FrameError::TooLong => write!(f, "frame longer than {MAX_ENCODED_LEN} bytes dropped"),
            FrameError::Cobs => write!(f, "invalid COBS encoding"),
            FrameError::TooShort { len } => write!(f, "frame of {len} bytes is too short"),
            FrameError::Crc { received, computed } => {
                write!(f, "CRC mismatch: frame says {received:#010x}, bytes give {computed:#010x}")
            }
            FrameError::UnsupportedVersion { version } => {
                write!(f, "protocol version {version} (this end speaks {PROTOCOL_VERSION})")
            }
            FrameError::UnknownMessageType { message_type } => {
                write!(f, "unknown message type {message_type:#04x}")
            }
            FrameError::Payload { message_type, error } => {
                write!(f, "message type {message_type:#04x}: {error}")
            }
        }
    }
}

impl core::error::Error for FrameError {}

/// Encodes `message` as one frame on the wire: the COBS-encoded body followed by the 0x00 delimiter.
///
/// ```
/// use glidewright_protocol::{encode_frame, Decoder, Message};
/// let bytes = encode_frame(7, &Message::ParamListRequest)?;
/// assert_eq!(bytes.last(), Some(&0x00));
/// let frames = Decoder::new().push(&bytes);
/// assert_eq!(frames[0].as_ref().unwrap().message, Message::ParamListRequest);
/// # Ok::<(), glidewright_protocol::EncodeError>(())
/// ```
pub fn encode_frame(seq: u16, message: &Message) -> Result<Vec<u8>, EncodeError> {
    let mut body = Vec::with_capacity(64);
    body.push(PROTOCOL_VERSION);
    body.push(message.message_type());
    body.extend_from_slice(&seq.to_le_bytes());
    message.write_payload(&mut body)?;
    // Every message's strings are bounded well below this, so only a bug could trip it.
    debug_assert!(body.len() + CRC_LEN <= MAX_BODY_LEN);
    let crc = CRC.checksum(&body);
    body.extend_from_slice(&crc.to_le_bytes());
    let mut wire = cobs::encode_vec(&body);
    wire.push(0x00);
    Ok(wire)
}

/// Decodes one frame from its COBS bytes (without the 0x00 delimiter).
pub fn decode_frame(encoded: &[u8]) -> Result<Frame, FrameError> {
    if encoded.len() > MAX_ENCODED_LEN {
        return Err(FrameError::TooLong);
    }
    // COBS bytes never hold a 0x00; the cobs crate would stop there and report success.
    if encoded.contains(&0x00) {
        return Err(FrameError::Cobs);
    }
    let mut body = [0u8; MAX_ENCODED_LEN];
    let len = cobs::decode(encoded, &mut body).map_err(|_| FrameError::Cobs)?.frame_size();
    let body = &body[..len];
    if len < HEADER_LEN + CRC_LEN {
        return Err(FrameError::TooShort { len });
    }
    let (covered, crc) = body.split_at(len - CRC_LEN);
    let received = u32::from_le_bytes([crc[0], crc[1], crc[2], crc[3]]);
    let computed = CRC.checksum(covered);
    if received != computed {
        return Err(FrameError::Crc { received, computed });
    }
    let (version, message_type, seq) = (covered[0], covered[1], u16::from_le_bytes([covered[2], covered[3]]));
    // A Hello's layout is frozen, so a Hello of any version can be read and answered.
    if version != PROTOCOL_VERSION && message_type != message_type::HELLO {
        return Err(FrameError::UnsupportedVersion { version });
    }
    match Message::read_payload(message_type, &covered[HEADER_LEN..]) {
        None => Err(FrameError::UnknownMessageType { message_type }),
        Some(Err(error)) => Err(FrameError::Payload { message_type, error }),
        Some(Ok(message)) => Ok(Frame { seq, message }),
    }
}

/// Reads frames out of a byte stream that arrives in chunks of any size.
///
/// It buffers at most [`MAX_ENCODED_LEN`] bytes: a longer run without a delimiter is reported
/// once as [`FrameError::TooLong`] and skipped up to the next 0x00, where decoding resumes. Runs of
/// 0x00 (empty frames) are ignored, so a sender may write a 0x00 at any time to flush the
/// receiver's buffer, as after opening the port. Call [`Decoder::reset`] after a disconnect.
///
/// ```
/// use glidewright_protocol::{encode_frame, Decoder, Message, CommandKind};
/// let command = Message::Command { request_id: 1, kind: CommandKind::Abort };
/// let mut stream = vec![0x13, 0x37, 0x00]; // line noise, then a 0x00 that ends it
/// stream.extend(encode_frame(0, &command)?);
/// let mut decoder = Decoder::new();
/// let mut messages = Vec::new();
/// for chunk in stream.chunks(3) {
///     for frame in decoder.push(chunk) {
///         if let Ok(frame) = frame {
///             messages.push(frame.message);
///         }
///     }
/// }
/// assert_eq!(messages, [command]); // the noise was one FrameError
/// # Ok::<(), glidewright_protocol::EncodeError>(())
/// ```
#[derive(Clone, Debug, Default)]
pub struct Decoder {
    buffer: Vec<u8>,
    /// Set once the current frame overflowed: its bytes are skipped up to the next delimiter.
    skipping: bool,
}

impl Decoder {
    /// An empty decoder.
    pub fn new() -> Decoder {
        Decoder { buffer: Vec::with_capacity(MAX_ENCODED_LEN), skipping: false }
    }

    /// Feeds `bytes` in; returns every frame they complete, good or bad, in order.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<Result<Frame, FrameError>> {
        let mut frames = Vec::new();
        for &byte in bytes {
            if byte == 0x00 {
                if !self.skipping && !self.buffer.is_empty() {
                    frames.push(decode_frame(&self.buffer));
                }
                self.reset();
            } else if self.skipping {
                // Dropping an over-long frame up to its end.
            } else if self.buffer.len() == MAX_ENCODED_LEN {
                frames.push(Err(FrameError::TooLong));
                self.buffer.clear();
                self.skipping = true;
            } else {
                self.buffer.push(byte);
            }
        }
        frames
    }

    /// Forgets a partial frame (after a disconnect, so its tail does not join the next frame).
    pub fn reset(&mut self) {
        self.buffer.clear();
        self.skipping = false;
    }

    /// Whether part of a frame is waiting for its delimiter.
    pub fn is_mid_frame(&self) -> bool {
        !self.buffer.is_empty() || self.skipping
    }
}
