//! The simulated glider's end of the wire: the protocol's device and the glider, joined.

use glidewright_protocol::{Capabilities, Device, SavedLoad, SavedParamsError};

use crate::glider::SimGlider;

/// What the simulator says it runs, in its Hello (and, as 10000 major + 100 minor + patch, in
/// the read-only `firmware_version` parameter).
pub const FIRMWARE_VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "-sim");

/// A simulated glider on a byte stream: feed it what the host wrote, and write what
/// [`SimLink::poll`] returns back to the host. The glider's physics runs on the time passed to
/// `poll`, so a caller can run it in real time, faster, or as fast as it likes in a test.
pub struct SimLink {
    device: Device,
    glider: SimGlider,
    last_poll_ms: Option<u32>,
}

impl SimLink {
    /// A link to `glider`, answering as a glider with every piece of hardware, marked
    /// simulated.
    pub fn new(glider: SimGlider) -> SimLink {
        let capabilities = Capabilities::GLIDER | Capabilities::SIMULATED;
        SimLink { device: Device::new(FIRMWARE_VERSION, capabilities), glider, last_poll_ms: None }
    }

    /// Takes bytes the host wrote, in any cuts; damaged frames are counted and dropped.
    pub fn feed(&mut self, bytes: &[u8]) {
        self.device.receive(bytes, &mut self.glider);
    }

    /// Lets the glider fly up to `now_ms` (the caller's millisecond clock, wrapping; the first
    /// call only starts it) and returns the bytes to send: answers, then telemetry when due.
    pub fn poll(&mut self, now_ms: u32) -> Vec<u8> {
        if let Some(last) = self.last_poll_ms {
            self.glider.advance(f64::from(now_ms.wrapping_sub(last)) / 1000.0);
        }
        self.last_poll_ms = Some(now_ms);
        self.device.poll(now_ms, &self.glider).concat()
    }

    /// Switches the glider off and on: a new device end on the defaults, which loads the
    /// parameter store's image (if a save was ever accepted) and drives the setpoints, as the
    /// firmware boots. Returns what the load took (`None`: nothing was ever saved).
    pub fn power_cycle(&mut self) -> Option<Result<SavedLoad, SavedParamsError>> {
        let mut device = Device::new(FIRMWARE_VERSION, self.device.hello().capabilities);
        let load = self.glider.saved_params().map(|image| device.load_saved(image));
        self.glider.power_cycle();
        device.drive_setpoints(&mut self.glider);
        self.device = device;
        load
    }

    /// The port closed: forget a partial frame.
    pub fn disconnected(&mut self) {
        self.device.disconnected();
    }

    /// The protocol's device end (parameter values, counters).
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// The simulated glider.
    pub fn glider(&self) -> &SimGlider {
        &self.glider
    }

    /// The simulated glider, to change it (its battery, say) behind the protocol's back.
    pub fn glider_mut(&mut self) -> &mut SimGlider {
        &mut self.glider
    }
}
