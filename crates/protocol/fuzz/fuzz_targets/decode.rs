//! Arbitrary bytes into the decoder, then into a device and a host, cut into chunks whose sizes
//! the input's first byte picks. Nothing may panic, and no parameter may leave its range.

#![no_main]

use glidewright_protocol::{Capabilities, Decoder, Device, Host, HostConfig, PARAMS};
use libfuzzer_sys::fuzz_target;

#[path = "null_hardware.rs"]
mod null_hardware;
use null_hardware::Null;

fuzz_target!(|data: &[u8]| {
    let Some((&chunk, bytes)) = data.split_first() else { return };
    let chunk = usize::from(chunk).max(1);
    let mut decoder = Decoder::new();
    let mut device = Device::new("fuzz", Capabilities::GLIDER);
    let mut host = Host::new(HostConfig::default());
    let mut hardware = Null;
    for (t, piece) in bytes.chunks(chunk).enumerate() {
        let _ = decoder.push(piece);
        device.receive(piece, &mut hardware);
        host.receive(piece);
        let _ = device.poll(t as u32, &hardware);
        let _ = host.poll(t as u32 * 100);
        while host.next_event().is_some() {}
    }
    for (spec, &value) in PARAMS.iter().zip(device.values()) {
        assert!(spec.check(value).is_ok());
    }
});
