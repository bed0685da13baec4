//! Every message survives encoding and decoding unchanged.

mod common;

use glidewright_protocol::{
    decode_frame, encode_frame, message_type, Decoder, EncodeError, Message, ParamRef, ParamValue, MAX_ENCODED_LEN,
    PROTOCOL_VERSION,
};

#[test]
fn every_message_round_trips() {
    let messages = common::sample_messages();
    let types: std::collections::BTreeSet<u8> = messages.iter().map(Message::message_type).collect();
    assert_eq!(types.len(), 9, "every message type is covered");
    for (seq, message) in messages.iter().enumerate() {
        let seq = (seq as u16).wrapping_mul(4099);
        let wire = encode_frame(seq, message).unwrap();
        assert_eq!(wire.last(), Some(&0), "a frame ends with the delimiter");
        assert!(!wire[..wire.len() - 1].contains(&0), "no 0x00 inside a frame");
        assert!(wire.len() <= MAX_ENCODED_LEN + 1, "{message:?} fits a frame");
        let frame = decode_frame(&wire[..wire.len() - 1]).unwrap();
        assert_eq!((frame.seq, &frame.message), (seq, message));
        let mut decoder = Decoder::new();
        let frames = decoder.push(&wire);
        assert_eq!(frames, [Ok(frame)]);
        assert!(!decoder.is_mid_frame());
    }
}

#[test]
fn frame_body_layout_is_as_documented() {
    let message = Message::ParamSet { request_id: 0x0102, index: 1, value: 120.0 };
    let wire = encode_frame(0x0A0B, &message).unwrap();
    let body = cobs::decode_vec(&wire[..wire.len() - 1]).unwrap();
    assert_eq!(body[0], PROTOCOL_VERSION);
    assert_eq!(body[1], message_type::PARAM_SET);
    assert_eq!(&body[2..4], &[0x0B, 0x0A]);
    assert_eq!(&body[4..6], &[0x02, 0x01]);
    assert_eq!(&body[6..8], &[0x01, 0x00]);
    assert_eq!(&body[8..12], &120.0f32.to_le_bytes());
    let crc = glidewright_protocol::CRC.checksum(&body[..12]);
    assert_eq!(&body[12..], &crc.to_le_bytes());
    assert_eq!(glidewright_protocol::CRC.checksum(b"123456789"), 0xCBF4_3926);
}

#[test]
fn over_long_strings_are_refused_when_encoding() {
    let message =
        Message::ParamValue(ParamValue { index: 0, count: 1, value: 0.0, name: "a_name_longer_than_16".into() });
    assert_eq!(encode_frame(0, &message), Err(EncodeError::StringTooLong { len: 21, max: 16 }));
    let get = Message::ParamGet(ParamRef::Name("n".repeat(17)));
    assert!(encode_frame(0, &get).is_err());
}

#[test]
fn trailing_payload_bytes_are_ignored() {
    // A later protocol may append fields; an older receiver reads what it knows.
    let mut payload = Vec::new();
    let abort = Message::Command { request_id: 9, kind: glidewright_protocol::CommandKind::Abort };
    abort.write_payload(&mut payload).unwrap();
    payload.extend_from_slice(&[1, 2, 3]);
    assert_eq!(Message::read_payload(message_type::COMMAND, &payload), Some(Ok(abort)));
}

#[cfg(feature = "serde")]
#[test]
fn every_message_round_trips_through_json() {
    for message in common::sample_messages() {
        let json = serde_json::to_string(&message).unwrap();
        let back: Message = serde_json::from_str(&json).unwrap();
        assert_eq!(back, message, "{json}");
    }
}
