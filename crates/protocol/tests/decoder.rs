//! The streaming decoder against what a serial line delivers: cuts, garbage, damage, overflow.

mod common;

use glidewright_protocol::{
    encode_frame, message_type, Capabilities, Decoder, Frame, FrameError, Hello, Message, CRC, MAX_ENCODED_LEN,
    PROTOCOL_VERSION,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn stream_of_samples() -> (Vec<u8>, Vec<Message>) {
    let messages = common::sample_messages();
    let mut stream = Vec::new();
    for (seq, message) in messages.iter().enumerate() {
        stream.extend(encode_frame(seq as u16, message).unwrap());
    }
    (stream, messages)
}

fn good(results: Vec<Result<Frame, FrameError>>) -> Vec<Message> {
    results.into_iter().filter_map(Result::ok).map(|frame| frame.message).collect()
}

#[test]
fn concatenated_frames_in_one_chunk() {
    let (stream, messages) = stream_of_samples();
    let results = Decoder::new().push(&stream);
    assert!(results.iter().all(Result::is_ok));
    assert_eq!(good(results), messages);
}

#[test]
fn frames_split_into_one_byte_chunks() {
    let (stream, messages) = stream_of_samples();
    let mut decoder = Decoder::new();
    let mut results = Vec::new();
    for byte in &stream {
        results.extend(decoder.push(std::slice::from_ref(byte)));
    }
    assert_eq!(good(results), messages);
}

#[test]
fn frames_split_at_random_points() {
    let (stream, messages) = stream_of_samples();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..100 {
        let mut decoder = Decoder::new();
        let mut results = Vec::new();
        let mut rest = &stream[..];
        while !rest.is_empty() {
            let (chunk, tail) = rest.split_at(rng.random_range(1..=rest.len().min(64)));
            results.extend(decoder.push(chunk));
            rest = tail;
        }
        assert_eq!(good(results), messages);
    }
}

#[test]
fn random_garbage_never_panics_and_the_next_frame_gets_through() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let telemetry = common::sample_messages().pop().unwrap();
    let frame = encode_frame(5, &telemetry).unwrap();
    for _ in 0..2000 {
        let mut decoder = Decoder::new();
        let garbage: Vec<u8> = (0..rng.random_range(0..700)).map(|_| rng.random()).collect();
        let results = decoder.push(&garbage);
        // Garbage may by chance look like COBS, but it never passes the CRC.
        assert!(results.iter().all(Result::is_err), "{results:?}");
        // Resynchronise: a 0x00 ends whatever was half-read, then the frame decodes.
        let mut after = decoder.push(&[0x00]);
        after.extend(decoder.push(&frame));
        assert_eq!(after.pop(), Some(Ok(Frame { seq: 5, message: telemetry.clone() })));
    }
}

#[test]
fn truncated_frames_are_errors_and_do_not_hide_the_next() {
    let (_, messages) = stream_of_samples();
    for message in &messages {
        let wire = encode_frame(1, message).unwrap();
        for cut in 1..wire.len() - 1 {
            let mut decoder = Decoder::new();
            // The cut frame's tail is lost, its delimiter too: the port closed mid-frame.
            assert!(decoder.push(&wire[..cut]).is_empty());
            assert!(decoder.is_mid_frame());
            decoder.reset();
            assert_eq!(good(decoder.push(&wire)), std::slice::from_ref(message));
            // Or the line glitched and the delimiter came early: an error, then the next frame.
            let mut decoder = Decoder::new();
            let mut damaged = wire[..cut].to_vec();
            damaged.push(0);
            let results = decoder.push(&damaged);
            assert_eq!(results.len(), 1);
            assert!(results[0].is_err());
            assert_eq!(good(decoder.push(&wire)), std::slice::from_ref(message));
        }
    }
}

#[test]
fn an_over_long_frame_is_dropped_once_and_decoding_resumes() {
    let mut decoder = Decoder::new();
    let long = vec![0x42u8; MAX_ENCODED_LEN * 3];
    let results = decoder.push(&long);
    assert_eq!(results, [Err(FrameError::TooLong)]);
    assert!(decoder.is_mid_frame());
    let abort = Message::Command { request_id: 2, kind: glidewright_protocol::CommandKind::Abort };
    let frame = encode_frame(9, &abort).unwrap();
    // Still skipping up to the next 0x00; the frame after it decodes.
    let mut results = decoder.push(&[0x42, 0x42, 0x00]);
    results.extend(decoder.push(&frame));
    assert_eq!(good(results), [abort]);
    // Exactly the limit is still buffered, one byte more is not.
    let mut decoder = Decoder::new();
    assert!(decoder.push(&vec![1; MAX_ENCODED_LEN]).is_empty());
    assert_eq!(decoder.push(&[1]), [Err(FrameError::TooLong)]);
}

#[test]
fn every_single_byte_flip_is_caught() {
    let (_, messages) = stream_of_samples();
    for message in &messages {
        let wire = encode_frame(3, message).unwrap();
        for position in 0..wire.len() - 1 {
            for flip in [0x01u8, 0x80, 0xFF, 0x5A] {
                let mut damaged = wire.clone();
                damaged[position] ^= flip;
                let results = Decoder::new().push(&damaged);
                assert!(good(results).is_empty(), "flip {flip:#x} at {position} of {message:?}");
            }
        }
    }
}

/// Builds a frame with any header, for the version and type rules.
fn raw_frame(version: u8, message_type: u8, payload: &[u8]) -> Vec<u8> {
    let mut body = vec![version, message_type, 0, 0];
    body.extend_from_slice(payload);
    body.extend_from_slice(&CRC.checksum(&body).to_le_bytes());
    let mut wire = cobs::encode_vec(&body);
    wire.push(0);
    wire
}

#[test]
fn other_versions_are_refused_except_their_hello() {
    let other = PROTOCOL_VERSION + 1;
    let mut payload = Vec::new();
    Message::ParamListRequest.write_payload(&mut payload).unwrap();
    let results = Decoder::new().push(&raw_frame(other, message_type::PARAM_LIST_REQUEST, &payload));
    assert_eq!(results, [Err(FrameError::UnsupportedVersion { version: other })]);

    let hello = Message::Hello(Hello {
        protocol_version: other,
        firmware_version: "9.0.0".into(),
        capabilities: Capabilities::GLIDER,
    });
    let mut payload = Vec::new();
    hello.write_payload(&mut payload).unwrap();
    let results = Decoder::new().push(&raw_frame(other, message_type::HELLO, &payload));
    assert_eq!(good(results), [hello]);
}

#[test]
fn unknown_types_and_bad_payloads_are_errors() {
    let results = Decoder::new().push(&raw_frame(PROTOCOL_VERSION, 0x7F, &[1, 2, 3]));
    assert_eq!(results, [Err(FrameError::UnknownMessageType { message_type: 0x7F })]);
    let results = Decoder::new().push(&raw_frame(PROTOCOL_VERSION, message_type::TELEMETRY, &[0; 32]));
    assert!(matches!(results[..], [Err(FrameError::Payload { message_type: 0x30, .. })]));
    // A telemetry state code that means nothing.
    let mut payload = vec![0u8; 32];
    payload.push(99);
    let results = Decoder::new().push(&raw_frame(PROTOCOL_VERSION, message_type::TELEMETRY, &payload));
    assert!(matches!(results[..], [Err(FrameError::Payload { message_type: 0x30, .. })]));
    // A name that is not UTF-8.
    let payload = [1, 2, 0xC3, 0x28];
    let results = Decoder::new().push(&raw_frame(PROTOCOL_VERSION, message_type::PARAM_GET, &payload));
    assert!(matches!(results[..], [Err(FrameError::Payload { .. })]));
    // Too short for a header and a CRC.
    let results = Decoder::new().push(&[0x03, 0x01, 0x01, 0x00]);
    assert_eq!(results, [Err(FrameError::TooShort { len: 2 })]);
}

#[test]
fn runs_of_delimiters_are_ignored() {
    let abort = Message::Command { request_id: 1, kind: glidewright_protocol::CommandKind::Abort };
    let mut stream = vec![0, 0, 0];
    stream.extend(encode_frame(0, &abort).unwrap());
    stream.extend([0, 0]);
    let results = Decoder::new().push(&stream);
    assert_eq!(good(results.clone()), [abort]);
    assert_eq!(results.len(), 1);
}

#[test]
fn decode_frame_refuses_a_delimiter_inside() {
    let abort = Message::Command { request_id: 1, kind: glidewright_protocol::CommandKind::Abort };
    let wire = encode_frame(0, &abort).unwrap();
    let mut with_tail = wire.clone();
    with_tail.extend_from_slice(&[1, 2, 3]);
    assert_eq!(glidewright_protocol::decode_frame(&with_tail), Err(FrameError::Cobs));
    assert_eq!(glidewright_protocol::decode_frame(&[]), Err(FrameError::Cobs));
}
