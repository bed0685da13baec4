//! `glidewright link`: the glider's parameters, commands and telemetry from the terminal, over a
//! serial port (the real glider's USB serial, or the pty of `glidewright glider-sim`). The
//! protocol's `Host` does the talking; this is the port and the printing.

use std::io::{self, ErrorKind, Read, Write};
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use clap::builder::TypedValueParser as _;
use clap::{Args, Subcommand};
use glidewright_protocol::{
    param, param_index, plan_restore, CommandKind, CommandResult, Host, HostConfig, HostEvent, ParamBackup,
    ParamResult, ParamSpec, RestoreStatus, Telemetry, PARAMS,
};
use serde_json::json;
use serialport::{ClearBuffer, SerialPort};

/// How long one read waits for bytes.
const READ_TIMEOUT: Duration = Duration::from_millis(10);
/// A last guard over any one exchange; the host's own retries give up well before (about 2 s).
const EXCHANGE_DEADLINE: Duration = Duration::from_secs(15);

/// `glidewright link` options.
#[derive(Args, Debug, Clone)]
pub struct LinkArgs {
    /// Serial port of the glider, e.g. /dev/ttyACM0, or the pty that `glidewright glider-sim`
    /// prints.
    #[arg(long)]
    pub port: String,
    /// Baud rate (USB serial and ptys ignore it).
    #[arg(long, default_value_t = 115_200)]
    pub baud: u32,
    /// Print JSON: one document, or one line per telemetry sample for `monitor`.
    #[arg(long, global = true)]
    pub json: bool,
    #[command(subcommand)]
    pub action: LinkAction,
}

/// What to do over the link.
#[derive(Subcommand, Debug, Clone)]
pub enum LinkAction {
    /// Every parameter with its value, unit and allowed range.
    GetAll {
        /// Also write the writable ones to this backup file (`glidewright-params/1`), for
        /// `set --from`.
        #[arg(long)]
        out: Option<std::path::PathBuf>,
    },
    /// One parameter's value.
    Get {
        /// The parameter's name (`get-all` lists them).
        name: String,
    },
    /// Set a parameter; values outside its range are refused here and never sent. With
    /// `--from`, restore a backup file: the plan (each line: change, no change, or why it is
    /// not sent) is printed, and the changes are sent only with `--yes`.
    Set {
        /// The parameter's name.
        #[arg(required_unless_present = "from")]
        name: Option<String>,
        /// The new value, in the parameter's unit.
        #[arg(allow_negative_numbers = true, required_unless_present = "from")]
        value: Option<f32>,
        /// A backup file (`get-all --out`) to restore instead.
        #[arg(long, conflicts_with_all = ["name", "value"])]
        from: Option<std::path::PathBuf>,
        /// Send the restore's changes (without it, `--from` only prints the plan).
        #[arg(long, requires = "from")]
        yes: bool,
        /// Then save every value to the glider's memory, so a power cycle keeps them (a set
        /// alone lasts until the glider is switched off; `command save` does the same later).
        #[arg(long)]
        save: bool,
    },
    /// Run a command on the glider.
    Command {
        /// What to run.
        #[arg(value_parser = command_parser())]
        name: CommandKind,
    },
    /// Print telemetry as it arrives.
    Monitor {
        /// Stop after this many seconds (default: until interrupted).
        #[arg(long)]
        seconds: Option<f64>,
    },
    /// Serve the port's raw bytes on a WebSocket (127.0.0.1:PORT, binary messages, one client
    /// at a time; the line `ws: URL` says where), as `glider-sim --ws` serves the simulator:
    /// the browser's tests reach a real glider or the emulated firmware through it. Runs
    /// until killed.
    Bridge {
        /// The WebSocket's port (0 picks a free one).
        #[arg(long, value_name = "PORT", default_value_t = 0)]
        ws: u16,
    },
}

/// The glider's commands by their protocol names (`start-dive`, `abort`, `home-shifter`,
/// `zero-depth`, `save`), refused with the list when misspelt.
fn command_parser() -> impl clap::builder::TypedValueParser<Value = CommandKind> {
    clap::builder::PossibleValuesParser::new(CommandKind::NAMES.iter().copied())
        .map(|name| name.parse::<CommandKind>().expect("a possible value is a command's name"))
}

/// Runs one `glidewright link` action.
pub fn run(args: &LinkArgs) -> Result<()> {
    // Refuse bad names and values before touching the port: nothing invalid is ever sent.
    match &args.action {
        LinkAction::Get { name } => {
            known(name)?;
        }
        LinkAction::Set { name: Some(name), value: Some(value), .. } => check_set(name, *value)?,
        LinkAction::Monitor { seconds: Some(s) } if !(s.is_finite() && (0.0..=MAX_MONITOR_SECONDS).contains(s)) => {
            return Err(crate::usage(format!("--seconds must be 0 to {MAX_MONITOR_SECONDS} (a week), got {s}")))
        }
        LinkAction::Bridge { ws } => return bridge(&args.port, args.baud, *ws),
        _ => {}
    }
    let mut session = Session::open(&args.port, args.baud)?;
    match &args.action {
        LinkAction::GetAll { out } => get_all(&mut session, out.as_deref(), args.json),
        LinkAction::Get { name } => get(&mut session, name, args.json),
        LinkAction::Set { from: Some(file), yes, save, .. } => {
            restore(&mut session, file, *yes)?;
            save_if(&mut session, *save && *yes, args.json)
        }
        LinkAction::Set { name: Some(name), value: Some(value), save, .. } => {
            set(&mut session, name, *value, args.json)?;
            save_if(&mut session, *save, args.json)
        }
        LinkAction::Set { .. } => unreachable!("clap requires a name and a value without --from"),
        LinkAction::Command { name } => command(&mut session, *name, args.json),
        LinkAction::Monitor { seconds } => monitor(&mut session, *seconds, args.json),
        LinkAction::Bridge { .. } => unreachable!("bridged before the session"),
    }
}

/// Relays bytes between the serial port and a WebSocket client until killed; the protocol is
/// the two ends' business.
fn bridge(path: &str, baud: u32, ws_port: u16) -> Result<()> {
    let mut port =
        serialport::new(path, baud).timeout(READ_TIMEOUT).open().with_context(|| format!("opening {path}"))?;
    let mut ws = crate::glider_sim::WsServer::bind(ws_port)?;
    print_line(&format!("ws: {}", ws.url()))?;
    let mut buffer = [0u8; 1024];
    loop {
        if ws.accept() {
            // A new client: whatever the port said to nobody is not its.
            port.clear(ClearBuffer::Input).context("clearing the port")?;
        }
        for bytes in ws.read() {
            port.write_all(&bytes).with_context(|| format!("writing {path}"))?;
        }
        match port.read(&mut buffer) {
            Ok(n) if n > 0 => ws.write(&buffer[..n]),
            Ok(_) => {}
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted) => {}
            Err(e) => return Err(e).with_context(|| format!("reading {path}")),
        }
    }
}

fn known(name: &str) -> Result<&'static ParamSpec> {
    param(name).ok_or_else(|| {
        let names: Vec<&str> = PARAMS.iter().map(|spec| spec.name).collect();
        anyhow!("no parameter is called `{name}`; the glider has: {}", names.join(", "))
    })
}

fn check_set(name: &str, value: f32) -> Result<()> {
    let spec = known(name)?;
    if spec.read_only {
        bail!("{name} is read-only; nothing sent");
    }
    spec.check(value).map_err(|error| anyhow!("{name} = {value} refused, nothing sent: {error} ({})", spec.unit))
}

/// The open port and the protocol's host end, after the glider's hello.
struct Session {
    port: Box<dyn SerialPort>,
    path: String,
    host: Host,
    started: Instant,
}

impl Session {
    fn open(path: &str, baud: u32) -> Result<Session> {
        let port =
            serialport::new(path, baud).timeout(READ_TIMEOUT).open().with_context(|| format!("opening {path}"))?;
        // What waited in the buffer belongs to an earlier session (a simulator's telemetry, say).
        port.clear(ClearBuffer::Input).with_context(|| format!("clearing {path}"))?;
        let mut session =
            Session { port, path: path.to_string(), host: Host::new(HostConfig::default()), started: Instant::now() };
        session.host.connect();
        session.wait("the glider's hello", |event| match event {
            HostEvent::Connected(_) => Some(Ok(())),
            HostEvent::IncompatibleDevice(hello) => Some(Err(format!(
                "the glider speaks protocol version {} (firmware {}), this host {}: update the firmware or glidewright",
                hello.protocol_version,
                hello.firmware_version,
                glidewright_protocol::PROTOCOL_VERSION
            ))),
            HostEvent::ConnectTimedOut => Some(Err("no answer to hello".into())),
            _ => None,
        })?;
        Ok(session)
    }

    fn now_ms(&self) -> u32 {
        self.started.elapsed().as_millis() as u32
    }

    /// Writes what the host has to send and feeds it what arrived (waiting one read timeout).
    fn exchange(&mut self) -> Result<()> {
        for frame in self.host.poll(self.now_ms()) {
            self.port.write_all(&frame).with_context(|| format!("writing {}", self.path))?;
        }
        let mut buffer = [0u8; 1024];
        match self.port.read(&mut buffer) {
            Ok(n) => self.host.receive(&buffer[..n]),
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted) => {}
            Err(e) => return Err(e).with_context(|| format!("reading {}", self.path)),
        }
        Ok(())
    }

    /// Exchanges until `outcome` decides on an event; its `Err` is the reason for failing, told
    /// with what the line looked like.
    fn wait<T>(&mut self, what: &str, mut outcome: impl FnMut(HostEvent) -> Option<Result<T, String>>) -> Result<T> {
        let deadline = Instant::now() + EXCHANGE_DEADLINE;
        while Instant::now() < deadline {
            self.exchange()?;
            while let Some(event) = self.host.next_event() {
                if let Some(result) = outcome(event) {
                    return result.map_err(|why| self.failure(what, &why));
                }
            }
        }
        Err(self.failure(what, &format!("nothing within {} s", EXCHANGE_DEADLINE.as_secs())))
    }

    fn failure(&self, what: &str, why: &str) -> anyhow::Error {
        let garbled = self.host.stats().frame_errors;
        let line = if garbled > 0 && self.host.stats().frames_received == 0 {
            format!("; {garbled} garbled frames and nothing readable came back (wrong baud rate, or not a glider?)")
        } else if garbled > 0 {
            format!("; {garbled} garbled frames on the line")
        } else {
            String::new()
        };
        anyhow!("{} ({what}): {why}{line}", self.path)
    }
}

/// Prints a line; a closed stdout (`| head`) ends the program quietly.
fn print_line(line: &str) -> Result<()> {
    let mut out = io::stdout().lock();
    match writeln!(out, "{line}").and_then(|()| out.flush()) {
        Err(e) if e.kind() == ErrorKind::BrokenPipe => std::process::exit(0),
        other => other.context("writing stdout"),
    }
}

/// Reads every parameter (the table in the host afterwards).
fn read_all(session: &mut Session) -> Result<()> {
    session.host.request_all()?;
    session.wait("reading every parameter", |event| match event {
        HostEvent::ParamListComplete => Some(Ok(())),
        HostEvent::ParamListIncomplete { missing } => {
            let names: Vec<&str> = missing.iter().filter_map(|&i| PARAMS.get(i as usize)).map(|s| s.name).collect();
            Some(Err(format!("these never arrived: {}", names.join(", "))))
        }
        HostEvent::TableMismatch { index, name, count } => Some(Err(table_mismatch(index, &name, count))),
        _ => None,
    })
}

fn get_all(session: &mut Session, out: Option<&std::path::Path>, json: bool) -> Result<()> {
    read_all(session)?;
    if let Some(out) = out {
        let firmware = session.host.device().map(|d| d.firmware_version.to_string()).unwrap_or_default();
        let backup = ParamBackup::of(&firmware, session.host.values());
        std::fs::write(out, serde_json::to_string_pretty(&backup)? + "\n")
            .with_context(|| format!("writing {}", out.display()))?;
    }
    let rows: Vec<(&ParamSpec, f32)> =
        session.host.values().map(|(spec, value)| (spec, value.unwrap_or(f32::NAN))).collect();
    if json {
        let params: Vec<_> = rows
            .iter()
            .map(|(spec, value)| {
                json!({
                    "name": spec.name, "value": value, "unit": spec.unit, "min": spec.min, "max": spec.max,
                    "integer": spec.integer, "read_only": spec.read_only,
                })
            })
            .collect();
        return print_line(&serde_json::to_string_pretty(&params)?);
    }
    for (spec, value) in rows {
        let access = if spec.read_only { "  read-only" } else { "" };
        print_line(&format!("{:<17} {:>10} {:<7} {} .. {}{access}", spec.name, value, spec.unit, spec.min, spec.max))?;
    }
    Ok(())
}

/// Restores a backup file: reads the glider's values, prints the plan, and with `yes` sends the
/// changes one acknowledged set at a time.
fn restore(session: &mut Session, file: &std::path::Path, yes: bool) -> Result<()> {
    let text = crate::read_input(file)?;
    let backup: ParamBackup = serde_json::from_slice(&text)
        .with_context(|| format!("{} is not a parameter backup (glidewright-params/1)", file.display()))?;
    read_all(session)?;
    let plan = plan_restore(&backup, session.host.values()).map_err(|e| anyhow!("{}: {e}", file.display()))?;
    let shown = |v: Option<f32>| v.map_or("-".to_string(), |v| v.to_string());
    for l in &plan.lines {
        let what = match l.status {
            RestoreStatus::Change => "will be sent".to_string(),
            RestoreStatus::Same => "no change".to_string(),
            _ => l.reason.clone().unwrap_or_default(),
        };
        print_line(&format!(
            "{:<17} {:>10} -> {:<10} {:<5} {what}",
            l.name,
            shown(l.current),
            shown(l.restored),
            l.unit
        ))?;
    }
    let changes: Vec<(String, f32)> = plan.sends().map(|(n, v)| (n.to_string(), v)).collect();
    let problems = plan.problems();
    print_line(&format!(
        "{} change{} to send{}",
        changes.len(),
        if changes.len() == 1 { "" } else { "s" },
        if problems > 0 { format!("; {problems} line(s) the glider would refuse, not sent") } else { String::new() }
    ))?;
    if !yes {
        return print_line(if changes.is_empty() {
            "nothing to do"
        } else {
            "nothing sent: run again with --yes to send them"
        });
    }
    for (name, value) in changes {
        set(session, &name, value, false)?;
    }
    Ok(())
}

fn table_mismatch(index: u16, name: &str, count: u16) -> String {
    let ours = PARAMS.get(index as usize).map_or("nothing", |spec| spec.name);
    format!(
        "the glider's parameter {index} is `{name}` (of {count}), this host's is {ours} (of {}): \
         they were built from different tables",
        PARAMS.len()
    )
}

fn get(session: &mut Session, name: &str, json: bool) -> Result<()> {
    let spec = known(name)?;
    let wanted = param_index(name).expect("a known name has an index");
    // The host reads whole lists (with their retries); the one value is the one we print.
    session.host.request_all()?;
    let value = session.wait(&format!("reading {name}"), |event| match event {
        HostEvent::ParamValue { index, value } if index == wanted => Some(Ok(value)),
        HostEvent::ParamListIncomplete { .. } => Some(Err(format!("{name} never arrived"))),
        HostEvent::TableMismatch { index, name: theirs, count } if index == wanted => {
            Some(Err(table_mismatch(index, &theirs, count)))
        }
        _ => None,
    })?;
    if json {
        print_line(&json!({ "name": name, "value": value, "unit": spec.unit }).to_string())
    } else {
        print_line(&format!("{name} = {value} {}", spec.unit))
    }
}

fn set(session: &mut Session, name: &str, value: f32, json: bool) -> Result<()> {
    let spec = known(name)?;
    let id = session.host.set(name, value)?;
    let held = session.wait(&format!("setting {name} = {value}"), |event| match event {
        HostEvent::SetAcknowledged { request_id, value, .. } if request_id == id => Some(Ok(value)),
        HostEvent::SetRefused { request_id, result, .. } if request_id == id => {
            Some(Err(format!("the glider refused it: {}", refusal(result))))
        }
        HostEvent::SetTimedOut { request_id, .. } if request_id == id => {
            Some(Err("no acknowledgement after every retry".into()))
        }
        _ => None,
    })?;
    // The ack carries the value the glider holds now: a device that changed it (clamped it,
    // or lost it) has not done what was asked, and saying "acknowledged" would hide that.
    let holds_asked = held.to_bits() == value.to_bits();
    if json {
        print_line(
            &json!({ "name": name, "value": held, "asked": value, "unit": spec.unit, "acknowledged": true, "holds_asked": holds_asked })
                .to_string(),
        )?;
    } else if holds_asked {
        print_line(&format!("{name} = {held} {} (acknowledged)", spec.unit))?;
    }
    if !holds_asked {
        bail!("the glider acknowledged {name} = {value} {} but holds {held} {}", spec.unit, spec.unit);
    }
    Ok(())
}

/// The save command after a set, when asked for.
fn save_if(session: &mut Session, save: bool, json: bool) -> Result<()> {
    if save {
        command(session, CommandKind::SaveParams, json)?;
    }
    Ok(())
}

fn refusal(result: ParamResult) -> &'static str {
    match result {
        ParamResult::Accepted => "accepted",
        ParamResult::OutOfRange => "out of range (its table differs from this host's?)",
        ParamResult::ReadOnly => "read-only",
        ParamResult::UnknownParam => "no such parameter on the glider",
    }
}

fn command(session: &mut Session, name: CommandKind, json: bool) -> Result<()> {
    let id = session.host.command(name)?;
    let result = session.wait(name.name(), |event| match event {
        HostEvent::CommandAcknowledged { request_id, result, .. } if request_id == id => Some(Ok(result)),
        HostEvent::CommandTimedOut { request_id, .. } if request_id == id => {
            Some(Err("no acknowledgement after every retry".into()))
        }
        _ => None,
    })?;
    match result {
        CommandResult::Accepted => {}
        CommandResult::Rejected => {
            bail!("the glider refused {}: {}", name.name(), name.when_taken())
        }
        CommandResult::Unsupported => bail!("the glider has no hardware for {}", name.name()),
    }
    if json {
        print_line(&json!({ "command": name.name(), "result": "accepted" }).to_string())
    } else {
        print_line(&format!("{}: accepted", name.name()))
    }
}

/// The longest a `monitor` may be asked to run: a week.
const MAX_MONITOR_SECONDS: f64 = 7.0 * 24.0 * 3600.0;

fn monitor(session: &mut Session, seconds: Option<f64>, json: bool) -> Result<()> {
    let until = seconds.map(|s| Instant::now() + Duration::from_secs_f64(s));
    let mut samples = 0;
    while until.is_none_or(|until| Instant::now() < until) {
        session.exchange()?;
        while let Some(event) = session.host.next_event() {
            if let HostEvent::Telemetry(t) = event {
                samples += 1;
                print_line(&if json { serde_json::to_string(&t)? } else { telemetry_line(&t) })?;
            }
        }
    }
    if samples == 0 {
        bail!("{}: no telemetry in {} s (is telemetry_hz 0?)", session.path, seconds.unwrap_or(0.0));
    }
    Ok(())
}

fn telemetry_line(t: &Telemetry) -> String {
    format!(
        "{:>9.2} s  {:<10} depth {:>6.2} m  pitch {:>6.1} deg  roll {:>5.1} deg  heading {:>5.1} deg  \
         shifter {:>5.1} mm  pump {:>6.1} ml  battery {:.2} V",
        f64::from(t.time_ms) / 1000.0,
        t.state.name(),
        t.depth_m,
        t.pitch_deg,
        t.roll_deg,
        t.heading_deg,
        t.shifter_mm,
        t.pump_ml,
        t.battery_v
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_sets_are_refused_before_anything_is_sent() {
        let error = check_set("shifter_mm", 500.0).unwrap_err().to_string();
        assert!(error.contains("shifter_mm = 500 refused, nothing sent") && error.contains("from 0 to 160"), "{error}");
        assert!(check_set("shifter_mm", f32::NAN).is_err());
        assert!(check_set("dive_cycles", 2.5).unwrap_err().to_string().contains("whole numbers"));
        assert!(check_set("firmware_version", 1.0).unwrap_err().to_string().contains("read-only"));
        let error = check_set("shifter", 1.0).unwrap_err().to_string();
        assert!(error.contains("no parameter is called `shifter`") && error.contains("shifter_mm"), "{error}");
        assert!(check_set("pump_ml", -150.0).is_ok());
    }

    #[test]
    fn the_port_is_not_opened_for_a_refused_set() {
        let args = LinkArgs {
            port: "/nonexistent/port".into(),
            baud: 115_200,
            json: false,
            action: LinkAction::Set {
                name: Some("pump_ml".into()),
                value: Some(151.0),
                from: None,
                yes: false,
                save: false,
            },
        };
        let error = run(&args).unwrap_err().to_string();
        assert!(error.contains("refused, nothing sent"), "{error}");
    }

    #[test]
    fn a_session_talks_to_the_simulator() {
        use crate::glider_sim::{GliderSimArgs, Server};
        let mut server = Server::open(&GliderSimArgs {
            ws: None,
            no_pty: false,
            speedup: 1.0,
            design: None,
            model: "models".into(),
        })
        .unwrap();
        let path = server.pty_path().unwrap().to_string();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let running = stop.clone();
        let simulator = std::thread::spawn(move || {
            while !running.load(std::sync::atomic::Ordering::Relaxed) {
                server.tick().unwrap();
            }
        });
        let mut session = Session::open(&path, 115_200).unwrap();
        let id = session.host.set("ascent_pump_ml", 75.0).unwrap();
        let held = session
            .wait("set", |e| match e {
                HostEvent::SetAcknowledged { request_id, value, .. } if request_id == id => Some(Ok(value)),
                _ => None,
            })
            .unwrap();
        assert_eq!(held, 75.0);
        drop(session);
        // A second session on the same pty (the simulator keeps it open between hosts).
        let mut session = Session::open(&path, 115_200).unwrap();
        session.host.request_all().unwrap();
        session.wait("list", |e| (e == HostEvent::ParamListComplete).then_some(Ok(()))).unwrap();
        assert_eq!(session.host.value("ascent_pump_ml"), Some(75.0));
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        simulator.join().unwrap();
    }
}
