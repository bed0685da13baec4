//! The simulated glider inside the page ("Simulated glider" in the serial panel): the lab's
//! simulator ([`SimLink`](glidewright_sim::SimLink): the protocol's device end over the glide dynamics) on the page's
//! clock, so a class or a test flies a whole dive with no glider, no USB and no native process.
//! `www/serial.js` wraps it in an object shaped like a Web Serial port, so every byte goes
//! through the same [`Link`](crate::link::Link), frames, acks and resends as with a real glider.

use glidewright_sim::{SimGlider, SimLink};
#[cfg(target_arch = "wasm32")]
use wasm_bindgen::prelude::*;

/// The paper's glider as the simulator flies it, `speed` times faster than the page's clock.
#[cfg_attr(target_arch = "wasm32", wasm_bindgen)]
pub struct SimulatedGlider {
    link: SimLink,
    speed: f64,
    /// The page's clock and the glider's (ms) at the latest read.
    clocks: Option<(f64, f64)>,
}

#[cfg_attr(target_arch = "wasm32", wasm_bindgen)]
impl SimulatedGlider {
    /// A glider at rest at the surface, on the default parameters; `speed` is clamped to
    /// 1..=100 (a NaN is 1).
    #[cfg_attr(target_arch = "wasm32", wasm_bindgen(constructor))]
    pub fn new(speed: f64) -> SimulatedGlider {
        let mut glider = SimulatedGlider { link: SimLink::new(SimGlider::paper_glider()), speed: 1.0, clocks: None };
        glider.set_speed(speed);
        glider
    }

    /// How many times faster than the page the glider's time runs, from now on.
    pub fn set_speed(&mut self, speed: f64) {
        self.speed = if speed.is_nan() { 1.0 } else { speed.clamp(1.0, 100.0) };
    }

    /// Bytes the page wrote to the "port".
    pub fn write(&mut self, bytes: &[u8]) {
        self.link.feed(bytes);
    }

    /// The glider flies up to the page's `now_ms` (`performance.now()`); returns what it
    /// sends: answers, then telemetry as it falls due in its own time.
    pub fn read(&mut self, now_ms: f64) -> Vec<u8> {
        let now_ms = if now_ms.is_finite() { now_ms } else { 0.0 };
        let glider_ms = match self.clocks {
            // A page clock that stands or goes back moves nothing.
            Some((page, glider)) => glider + self.speed * (now_ms - page).max(0.0),
            None => 0.0,
        };
        self.clocks = Some((now_ms, glider_ms));
        self.link.poll(glider_ms as u64 as u32)
    }

    /// The port closed: a partial frame is forgotten.
    pub fn disconnected(&mut self) {
        self.link.disconnected();
    }

    /// Switches the glider off and on: it boots on the defaults and loads what a save put in its
    /// parameter store; returns that, in words.
    pub fn power_cycle(&mut self) -> String {
        match self.link.power_cycle() {
            None => "Switched off and on: nothing was ever saved, so it runs on the defaults.".into(),
            Some(Ok(load)) if load.refused.is_empty() => {
                format!("Switched off and on: {} saved parameters loaded from its store.", load.loaded)
            }
            Some(Ok(load)) => format!(
                "Switched off and on: {} saved parameters loaded; {} outside today's ranges kept their defaults.",
                load.loaded,
                load.refused.len()
            ),
            Some(Err(e)) => format!("Switched off and on: {e}, so it runs on the defaults."),
        }
    }

    /// The glider's state, as its telemetry names it (`idle`, `descending`, ...).
    pub fn state(&self) -> String {
        self.link.glider().state().to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::Link;

    /// The page's loop: the Link and the simulated glider, 20 ms of page time a turn.
    fn run(link: &mut Link, glider: &mut SimulatedGlider, from_ms: f64, to_ms: f64) {
        let mut now = from_ms;
        while now < to_ms {
            link.poll(now);
            glider.write(&link.take_outgoing());
            link.push_bytes(&glider.read(now), now);
            now += 20.0;
        }
    }

    #[test]
    fn a_dive_flown_ten_times_faster_than_the_page_comes_back_to_the_surface() {
        let (mut link, mut glider) = (Link::new(), SimulatedGlider::new(10.0));
        link.connect();
        run(&mut link, &mut glider, 0.0, 1_000.0);
        assert!(link.status().device.is_some_and(|d| d.simulated));
        link.set_param("dive_depth_m", 2.0).unwrap();
        link.command("start-dive").unwrap();
        let mut states = Vec::new();
        let mut now = 1_000.0;
        while now < 60_000.0 {
            run(&mut link, &mut glider, now, now + 500.0);
            now += 500.0;
            let state = glider.state();
            if states.last() != Some(&state) {
                states.push(state);
            }
            if states.len() > 2 && states.last().map(String::as_str) == Some("idle") {
                break;
            }
        }
        assert_eq!(states, ["descending", "pumping", "ascending", "surfaced", "idle"], "in {now} ms of page time");
        assert!(now < 60_000.0);
    }

    #[test]
    fn a_saved_value_comes_back_after_a_power_cycle() {
        let (mut link, mut glider) = (Link::new(), SimulatedGlider::new(1.0));
        link.connect();
        run(&mut link, &mut glider, 0.0, 500.0);
        link.set_param("dive_depth_m", 3.0).unwrap();
        run(&mut link, &mut glider, 500.0, 1_000.0);
        assert_eq!(link.status().unsaved, ["dive_depth_m"]);
        link.command("save").unwrap();
        run(&mut link, &mut glider, 1_000.0, 1_500.0);
        assert!(link.status().unsaved.is_empty());
        assert!(glider.power_cycle().contains("loaded from its store"), "{}", glider.power_cycle());
        link.connect();
        link.request_all_params().unwrap();
        run(&mut link, &mut glider, 1_500.0, 3_000.0);
        let row = link.param_rows().into_iter().find(|r| r.name == "dive_depth_m").unwrap();
        assert_eq!(row.value, Some(3.0));
    }
}
