//! The simulated glider: the protocol's device end on top of the glide dynamics, so that the
//! lab's link tool, the browser's serial panel and their tests can talk to a glider whose
//! telemetry is physical.
//!
//! Owns [`SimGlider`], the glider hardware as a simulation: it implements the protocol's
//! [`GliderHardware`](glidewright_protocol::GliderHardware) (actuator setpoints, the dive plan,
//! abort, homing, zeroing) and [`TelemetrySource`](glidewright_protocol::TelemetrySource) (depth
//! from a simulated pressure sensor, pitch from a simulated IMU), flies the dive plan through the
//! states the protocol defines, and steps the vertical-plane model of `glidewright-dynamics` as
//! [`SimGlider::advance`] is told time has passed. [`SimLink`] joins it to a protocol
//! [`Device`](glidewright_protocol::Device): bytes from the host in, bytes to the host out.
//! [`trim_setpoints`] and [`DiveLog`] join the designer to a glider, simulated or real, in the
//! same units: a design's trim as shifter and engine parameters, and a recorded dive's measured
//! glide (vertical speed from depth, pitch from the IMU, the effective L/D).
//!
//! **Invariant:** pure: no IO, no threads, no clocks (the caller passes the time), no
//! native-only dependencies; it builds for wasm32. It depends on `glidewright-protocol` and
//! `glidewright-dynamics` only (and serde, for the tuning results), never on the hull, the surrogate or the design crate: a caller
//! that wants a design's glider builds its [`Glider`](glidewright_dynamics::Glider) and
//! coefficient table and passes them to [`SimGlider::new`]. Ports, sockets and real time belong
//! to the CLI (`glidewright glider-sim`).
//!
//! ```
//! use glidewright_protocol::{Host, HostConfig, HostEvent};
//! use glidewright_sim::{SimGlider, SimLink};
//! let mut link = SimLink::new(SimGlider::paper_glider());
//! let mut host = Host::new(HostConfig::default());
//! host.connect();
//! host.set("dive_depth_m", 5.0)?;
//! for now_ms in (0..1000).step_by(10) {
//!     for frame in host.poll(now_ms) {
//!         link.feed(&frame);
//!     }
//!     host.receive(&link.poll(now_ms));
//! }
//! assert_eq!(link.device().value("dive_depth_m"), Some(5.0));
//! assert!(host.telemetry().is_some());
//! # Ok::<(), glidewright_protocol::HostError>(())
//! ```

mod glider;
mod link;
mod tuning;

pub use glider::{paper_hydrodynamics, SimGlider, ATMOSPHERE_PA, KG_PER_ML};
pub use link::{SimLink, FIRMWARE_VERSION};
pub use tuning::{
    trim_setpoints, DiveLog, Leg, LegGlide, MeasureOptions, MeasuredGlide, Setpoint, SpeedSource, TrimSetpoints,
    CSV_HEADER,
};
