//! What the cargo-fuzz target does (crates/protocol/fuzz), seeded and bounded so that every
//! `cargo test` runs it: arbitrary bytes, and damaged real frames, into the decoder, the device and
//! the host, in chunks of any size. The only assertion is that nothing panics and the state stays
//! sane (every parameter within its range on the device).

mod common;

use common::BenchGlider;
use glidewright_protocol::{encode_frame, Capabilities, Decoder, Device, Host, HostConfig, PARAMS};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const INPUTS: usize = 200_000;

/// Real frames of every message type, and valid sets with any index and value, to mutate.
fn seeds(rng: &mut ChaCha8Rng) -> Vec<Vec<u8>> {
    let mut frames: Vec<Vec<u8>> =
        common::sample_messages().iter().map(|m| encode_frame(rng.random(), m).unwrap()).collect();
    for _ in 0..64 {
        let set = glidewright_protocol::Message::ParamSet {
            request_id: rng.random(),
            index: rng.random_range(0..PARAMS.len() as u16 + 2),
            value: f32::from_bits(rng.random()),
        };
        frames.push(encode_frame(0, &set).unwrap());
    }
    frames
}

fn input(rng: &mut ChaCha8Rng, seeds: &[Vec<u8>]) -> Vec<u8> {
    match rng.random_range(0..4) {
        // Pure noise, sometimes with delimiters in it.
        0 => (0..rng.random_range(0..600)).map(|_| rng.random()).collect(),
        1 => (0..rng.random_range(0..600)).map(|_| if rng.random_bool(0.05) { 0 } else { rng.random() }).collect(),
        // Real frames, some bytes changed, some cut, some joined.
        _ => {
            let mut bytes = Vec::new();
            for _ in 0..rng.random_range(1..6) {
                let mut frame = seeds[rng.random_range(0..seeds.len())].clone();
                if rng.random_bool(0.3) {
                    for _ in 0..rng.random_range(1..4) {
                        let position = rng.random_range(0..frame.len());
                        frame[position] = rng.random();
                    }
                }
                if rng.random_bool(0.2) {
                    frame.truncate(rng.random_range(1..=frame.len()));
                }
                bytes.extend(frame);
            }
            bytes
        }
    }
}

#[test]
fn arbitrary_bytes_never_panic_anything() {
    let mut rng = ChaCha8Rng::seed_from_u64(0xF0221);
    let seeds = seeds(&mut rng);
    let mut glider = BenchGlider::default();
    // One long-lived device and host see every input, as on a real link; fresh ones see some.
    let mut device = Device::new("1.0.0", Capabilities::GLIDER);
    let mut host = Host::new(HostConfig::default());
    let mut decoded = 0usize;
    for n in 0..INPUTS {
        let bytes = input(&mut rng, &seeds);
        let mut decoder = Decoder::new();
        let mut rest = &bytes[..];
        while !rest.is_empty() {
            let (chunk, tail) = rest.split_at(rng.random_range(1..=rest.len()));
            decoded += decoder.push(chunk).iter().filter(|r| r.is_ok()).count();
            device.receive(chunk, &mut glider);
            host.receive(chunk);
            rest = tail;
        }
        device.poll(n as u32, &glider);
        host.poll(n as u32);
        while host.next_event().is_some() {}
        if n % 1000 == 0 {
            device.disconnected();
            host.connect();
        }
    }
    for (spec, &value) in PARAMS.iter().zip(device.values()) {
        assert!(spec.check(value).is_ok(), "{} = {value}", spec.name);
    }
    // The mutated frames did exercise the decoders past the CRC.
    assert!(decoded > 100_000, "{decoded}");
    eprintln!("{INPUTS} inputs, {decoded} frames decoded, device {:?}", device.stats());
}
