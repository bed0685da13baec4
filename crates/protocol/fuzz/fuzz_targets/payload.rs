//! Arbitrary payloads straight into the message reader, past the CRC that guards the decode
//! target, and what reads into a device and a host. The first byte is the message type.

#![no_main]

use glidewright_protocol::{Capabilities, Device, Host, HostConfig, Message, PARAMS};
use libfuzzer_sys::fuzz_target;

#[path = "null_hardware.rs"]
mod null_hardware;
use null_hardware::Null;

fuzz_target!(|data: &[u8]| {
    let Some((&message_type, payload)) = data.split_first() else { return };
    let Some(Ok(message)) = Message::read_payload(message_type, payload) else { return };
    // What was read writes back to a payload that reads the same (NaN floats aside).
    let mut again = Vec::new();
    if message.write_payload(&mut again).is_ok() {
        assert!(payload.starts_with(&again));
    }
    let mut device = Device::new("fuzz", Capabilities::GLIDER);
    device.handle(message.clone(), &mut Null);
    for (spec, &value) in PARAMS.iter().zip(device.values()) {
        assert!(spec.check(value).is_ok());
    }
    let mut host = Host::new(HostConfig::default());
    host.handle(message);
    let _ = host.poll(0);
});
