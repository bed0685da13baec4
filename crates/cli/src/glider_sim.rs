//! `glidewright glider-sim`: the simulated glider (`glidewright-sim`) on a pseudo-terminal, so
//! that `glidewright link` and anything else that opens a serial port can talk to it, and over a
//! WebSocket for the browser's tests. Real time (or sped up) and the IO live here; the glider
//! and its protocol end are pure.

use std::io::{self, ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{mpsc, Arc};
use std::thread;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Args;
use glidewright_design::glider_for_design;
use glidewright_dynamics::Hardware;
use glidewright_hull::ShapeSpace;
use glidewright_protocol::PUMP_REACH_ML;
use glidewright_sim::{SimGlider, SimLink, KG_PER_ML};
use serialport::{SerialPort, TTYPort};
use tungstenite::{HandshakeError, Message as WsMessage, WebSocket};

/// How long one turn of the loop waits for bytes: short beside the host's 300 ms ack timeout,
/// long enough to leave the CPU alone.
const TICK: Duration = Duration::from_millis(5);

/// `glidewright glider-sim` options.
#[derive(Args, Debug, Clone)]
pub struct GliderSimArgs {
    /// Also serve the same byte stream over a WebSocket on 127.0.0.1:PORT, binary messages
    /// carrying raw bytes, one client at a time (0 picks a free port; the line `ws: URL` on
    /// stdout says which).
    #[arg(long, value_name = "PORT")]
    pub ws: Option<u16>,
    /// Serve the WebSocket only, without a pseudo-terminal.
    #[arg(long, requires = "ws")]
    pub no_pty: bool,
    /// Simulated seconds per real second (1: real time).
    #[arg(long, default_value_t = 1.0)]
    pub speedup: f64,
    /// Fly this design (a design file, as `glidewright optimize --out` writes) instead of the
    /// paper's stand-in glider: its hull, its surrogate coefficients from --model, the paper's
    /// hardware with the protocol's ±150 ml engine.
    #[arg(long, value_name = "FILE")]
    pub design: Option<PathBuf>,
    /// Folder of the surrogate, for --design.
    #[arg(long, value_name = "DIR", default_value = "models", requires = "design")]
    pub model: PathBuf,
}

/// The glider to fly: the paper's stand-in, or `args.design` through the surrogate.
fn sim_glider(args: &GliderSimArgs) -> Result<SimGlider> {
    let Some(path) = &args.design else { return Ok(SimGlider::paper_glider()) };
    let design = crate::shapes::read_design(path)?;
    let surrogate = crate::surrogate::load(&args.model)?;
    // The protocol's engine reach, so that every pump_ml the table allows is one the model can hold.
    let hardware = Hardware { ballast: f64::from(PUMP_REACH_ML) * KG_PER_ML, ..Hardware::default() };
    let fly = glider_for_design(
        &ShapeSpace::default(),
        &surrogate,
        &design.params,
        glidewright_dynamics::SEAWATER_DENSITY,
        &hardware,
    )
    .with_context(|| format!("{} cannot fly", path.display()))?;
    Ok(SimGlider::new(fly.glider, Box::new(fly.table)))
}

/// Opens the pty and/or the WebSocket, prints where they are (`pty: PATH` first, then
/// `ws: URL`), and serves the simulated glider until killed.
pub fn run(args: &GliderSimArgs) -> Result<()> {
    let mut server = Server::open(args)?;
    let mut stdout = io::stdout().lock();
    if let Some(path) = server.pty_path() {
        writeln!(stdout, "pty: {path}")?;
    }
    if let Some(url) = server.ws_url() {
        writeln!(stdout, "ws: {url}")?;
    }
    stdout.flush()?;
    drop(stdout);
    let flying = args.design.as_ref().map_or("the paper's stand-in glider".to_string(), |d| d.display().to_string());
    eprintln!("glider-sim: serving {flying} at {}x real time; Ctrl-C stops", args.speedup);
    loop {
        server.tick()?;
    }
}

/// The simulated glider and the transports it is served on.
pub struct Server {
    link: SimLink,
    pty: Option<Pty>,
    ws: Option<WsServer>,
    speedup: f64,
    started: Instant,
}

impl Server {
    /// Opens what `args` asks for, with the paper's glider (or the `--design`) at rest at the
    /// surface.
    pub fn open(args: &GliderSimArgs) -> Result<Server> {
        if !(args.speedup.is_finite() && args.speedup > 0.0 && args.speedup <= 1000.0) {
            bail!("--speedup must lie in (0, 1000], got {}", args.speedup);
        }
        let glider = sim_glider(args)?;
        let pty = if args.no_pty { None } else { Some(Pty::open()?) };
        let ws = args.ws.map(WsServer::bind).transpose()?;
        Ok(Server { link: SimLink::new(glider), pty, ws, speedup: args.speedup, started: Instant::now() })
    }

    /// Where the pty's slave end is (what a host opens as its serial port).
    pub fn pty_path(&self) -> Option<&str> {
        self.pty.as_ref().map(|pty| pty.path.as_str())
    }

    /// The WebSocket's URL.
    pub fn ws_url(&self) -> Option<&str> {
        self.ws.as_ref().map(|ws| ws.url.as_str())
    }

    /// One turn: what the host wrote goes in (waiting at most [`TICK`] for it), the glider flies
    /// to now, and its answers and telemetry go out on every transport.
    pub fn tick(&mut self) -> Result<()> {
        match &mut self.pty {
            Some(pty) => {
                if let Some(bytes) = pty.read()? {
                    self.link.feed(&bytes);
                }
            }
            None => thread::sleep(TICK),
        }
        if let Some(ws) = &mut self.ws {
            if ws.accept() {
                // A new host: whatever half frame the last one left is not its.
                self.link.disconnected();
            }
            for bytes in ws.read() {
                self.link.feed(&bytes);
            }
        }
        let out = self.link.poll(sim_ms(self.started.elapsed(), self.speedup));
        if !out.is_empty() {
            if let Some(pty) = &mut self.pty {
                pty.write(&out)?;
            }
            if let Some(ws) = &mut self.ws {
                ws.write(&out);
            }
        }
        Ok(())
    }
}

/// The simulated clock: `elapsed` real time times `speedup`, in ms (wrapping, as the device's).
fn sim_ms(elapsed: Duration, speedup: f64) -> u32 {
    (elapsed.as_secs_f64() * speedup * 1000.0) as u64 as u32
}

/// A pseudo-terminal pair. The simulator keeps the slave end open too, so that the master never
/// sees a hang-up between two hosts, and the slave stays in raw mode.
struct Pty {
    master: TTYPort,
    _slave: TTYPort,
    path: String,
}

impl Pty {
    fn open() -> Result<Pty> {
        let (mut master, slave) = TTYPort::pair().context("opening a pseudo-terminal")?;
        master.set_timeout(TICK)?;
        let path = slave.name().context("the pseudo-terminal has no path")?;
        Ok(Pty { master, _slave: slave, path })
    }

    /// What the host wrote, waiting at most one tick for it.
    fn read(&mut self) -> Result<Option<Vec<u8>>> {
        let mut buffer = [0u8; 1024];
        match self.master.read(&mut buffer) {
            Ok(0) => Ok(None),
            Ok(n) => Ok(Some(buffer[..n].to_vec())),
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted) => {
                Ok(None)
            }
            Err(e) => Err(e).context("reading the pseudo-terminal"),
        }
    }

    /// Writes `bytes`; with no host reading, the slave's buffer fills and the rest is dropped,
    /// as a serial line drops what nobody listens to.
    fn write(&mut self, bytes: &[u8]) -> Result<()> {
        match self.master.write_all(bytes) {
            Ok(()) => Ok(()),
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock) => Ok(()),
            Err(e) => Err(e).context("writing the pseudo-terminal"),
        }
    }
}

/// A WebSocket server on 127.0.0.1 for one client at a time. Connections are accepted and
/// handshaken off the serving loop (a thread for the listener, one per handshake, at most
/// [`MAX_HANDSHAKES`] at once), so that a client that connects and says nothing holds up
/// neither the pty nor the next client; a handshaken client that finds another connected waits
/// in the queue until that one goes. `glidewright link bridge` serves a real serial port on it.
pub(crate) struct WsServer {
    handshaken: mpsc::Receiver<(WebSocket<TcpStream>, SocketAddr)>,
    client: Option<WebSocket<TcpStream>>,
    url: String,
}

/// Handshakes in progress at once; a connection beyond them is closed at once (a flood of idle
/// sockets costs a few threads, not memory without end).
const MAX_HANDSHAKES: usize = 8;

/// How long a client has to finish its handshake, in all (a slow trickle of bytes included).
const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(2);

impl WsServer {
    /// Listens on 127.0.0.1:`port` (0: a free one).
    pub(crate) fn bind(port: u16) -> Result<WsServer> {
        let listener =
            TcpListener::bind(("127.0.0.1", port)).with_context(|| format!("listening on 127.0.0.1:{port}"))?;
        let url = format!("ws://{}", listener.local_addr()?);
        let (sender, handshaken) = mpsc::channel();
        thread::Builder::new()
            .name("glider-sim-ws".into())
            .spawn(move || accept_connections(&listener, &sender))
            .context("starting the WebSocket listener")?;
        Ok(WsServer { handshaken, client: None, url })
    }

    /// The URL clients dial.
    pub(crate) fn url(&self) -> &str {
        &self.url
    }

    /// Takes a handshaken client when none is connected; true if one was taken.
    pub(crate) fn accept(&mut self) -> bool {
        if self.client.is_some() {
            return false;
        }
        let Ok((client, peer)) = self.handshaken.try_recv() else { return false };
        eprintln!("glider-sim: WebSocket client {peer} connected");
        self.client = Some(client);
        true
    }

    /// The binary messages that arrived; a closed or failed connection is dropped.
    pub(crate) fn read(&mut self) -> Vec<Vec<u8>> {
        let mut received = Vec::new();
        while let Some(client) = &mut self.client {
            match client.read() {
                Ok(WsMessage::Binary(bytes)) => received.push(bytes.to_vec()),
                // Pings are answered by tungstenite itself; text means nothing here.
                Ok(WsMessage::Close(_)) => self.drop_client("closed"),
                Ok(_) => {}
                Err(tungstenite::Error::Io(e)) if e.kind() == ErrorKind::WouldBlock => break,
                Err(e) => self.drop_client(&e.to_string()),
            }
        }
        received
    }

    /// Sends `bytes` as one binary message to the client, if one is connected.
    pub(crate) fn write(&mut self, bytes: &[u8]) {
        let Some(client) = &mut self.client else { return };
        match client.send(WsMessage::binary(bytes.to_vec())) {
            // Would block: queued, and written on a later send or read.
            Ok(()) => {}
            Err(tungstenite::Error::Io(e)) if e.kind() == ErrorKind::WouldBlock => {}
            Err(e) => self.drop_client(&e.to_string()),
        }
    }

    fn drop_client(&mut self, why: &str) {
        eprintln!("glider-sim: WebSocket client gone ({why})");
        self.client = None;
    }
}

/// The listener's thread: each connection handshaken on a thread of its own, the clients sent
/// to the serving loop; ends when the loop's side of the channel is gone.
fn accept_connections(listener: &TcpListener, handshaken: &mpsc::Sender<(WebSocket<TcpStream>, SocketAddr)>) {
    let in_flight = Arc::new(AtomicUsize::new(0));
    for stream in listener.incoming() {
        let Ok(stream) = stream else { continue };
        let peer = stream.peer_addr().unwrap_or_else(|_| SocketAddr::from(([0, 0, 0, 0], 0)));
        if in_flight.load(Ordering::SeqCst) >= MAX_HANDSHAKES {
            eprintln!("glider-sim: {MAX_HANDSHAKES} WebSocket handshakes already under way; closed {peer}");
            continue;
        }
        in_flight.fetch_add(1, Ordering::SeqCst);
        let (in_flight, handshaken) = (Arc::clone(&in_flight), handshaken.clone());
        let spawned = thread::Builder::new().name("glider-sim-handshake".into()).spawn(move || {
            let client = handshake(stream);
            in_flight.fetch_sub(1, Ordering::SeqCst);
            match client {
                Ok(client) => {
                    let _ = handshaken.send((client, peer));
                }
                Err(e) => eprintln!("glider-sim: WebSocket handshake with {peer} failed: {e:#}"),
            }
        });
        if spawned.is_err() {
            eprintln!("glider-sim: no thread for the handshake with {peer}; closed it");
        }
    }
}

/// The WebSocket handshake within [`HANDSHAKE_TIMEOUT`], then the socket made non-blocking for
/// the serving loop.
fn handshake(stream: TcpStream) -> Result<WebSocket<TcpStream>> {
    let deadline = Instant::now() + HANDSHAKE_TIMEOUT;
    stream.set_nonblocking(false)?;
    // Short reads, so that the deadline is checked between them.
    stream.set_read_timeout(Some(Duration::from_millis(100)))?;
    let mut attempt = tungstenite::accept(stream);
    let client = loop {
        match attempt {
            Ok(client) => break client,
            Err(HandshakeError::Interrupted(mid)) if Instant::now() < deadline => attempt = mid.handshake(),
            Err(HandshakeError::Interrupted(_)) => bail!("no handshake within {HANDSHAKE_TIMEOUT:?}"),
            Err(HandshakeError::Failure(e)) => bail!("{e}"),
        }
    };
    client.get_ref().set_nonblocking(true)?;
    client.get_ref().set_nodelay(true)?;
    Ok(client)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glidewright_protocol::{Host, HostConfig, HostEvent};

    fn args(ws: Option<u16>, no_pty: bool) -> GliderSimArgs {
        GliderSimArgs { ws, no_pty, speedup: 1.0, design: None, model: PathBuf::from("models") }
    }

    #[test]
    fn the_clock_runs_at_the_speedup() {
        assert_eq!(sim_ms(Duration::from_millis(1500), 1.0), 1500);
        assert_eq!(sim_ms(Duration::from_millis(1500), 20.0), 30_000);
        assert!(Server::open(&GliderSimArgs { speedup: 0.0, ..args(None, false) }).is_err());
        assert!(Server::open(&GliderSimArgs { speedup: f64::NAN, ..args(None, false) }).is_err());
    }

    /// Runs `host` against `server` until `done` holds of it or 5 s pass, moving bytes with
    /// `exchange`.
    fn converse(
        server: &mut Server,
        host: &mut Host,
        mut exchange: impl FnMut(&mut Host, u32),
        done: impl Fn(&Host) -> bool,
    ) -> bool {
        let started = Instant::now();
        while started.elapsed() < Duration::from_secs(5) {
            exchange(host, started.elapsed().as_millis() as u32);
            server.tick().unwrap();
            while host.next_event().is_some() {}
            if done(host) {
                return true;
            }
        }
        false
    }

    #[test]
    fn a_host_on_the_pty_reads_and_sets() {
        let mut server = Server::open(&args(None, false)).unwrap();
        let path = server.pty_path().unwrap().to_string();
        assert!(path.starts_with("/dev/"), "{path}");
        let mut port = serialport::new(&path, 115_200).timeout(Duration::from_millis(1)).open().unwrap();
        let mut host = Host::new(HostConfig::default());
        host.connect();
        host.request_all().unwrap();
        host.set("dive_depth_m", 4.0).unwrap();
        let mut exchange = |host: &mut Host, now: u32| {
            for frame in host.poll(now) {
                port.write_all(&frame).unwrap();
            }
            let mut buffer = [0u8; 1024];
            if let Ok(n) = port.read(&mut buffer) {
                host.receive(&buffer[..n]);
            }
        };
        let everything_read = |host: &Host| host.pending() == 0 && host.values().all(|(_, value)| value.is_some());
        assert!(converse(&mut server, &mut host, &mut exchange, everything_read));
        assert_eq!(host.value("dive_depth_m"), Some(4.0));
        assert!(converse(&mut server, &mut host, &mut exchange, |host| host.telemetry().is_some()));
    }

    #[test]
    fn idle_websocket_connections_hold_up_no_serial_set() {
        let mut server = Server::open(&args(Some(0), false)).unwrap();
        let address = server.ws_url().unwrap().trim_start_matches("ws://").to_string();
        // Three clients that connect and never say a word (before the handshake moved off the
        // loop, each held it for 2 s).
        let _idle: Vec<TcpStream> = (0..3).map(|_| TcpStream::connect(&address).unwrap()).collect();
        let path = server.pty_path().unwrap().to_string();
        let mut port = serialport::new(&path, 115_200).timeout(Duration::from_millis(1)).open().unwrap();
        let mut host = Host::new(HostConfig::default());
        host.connect();
        let mut buffer = [0u8; 1024];
        let started = Instant::now();
        let mut acknowledged = 0;
        for i in 0..100 {
            let wanted = 1.0 + i as f32 * 0.05;
            let id = host.set("dive_depth_m", wanted).unwrap();
            let sent = Instant::now();
            let acked = loop {
                assert!(sent.elapsed() < Duration::from_secs(5), "set {i} got no answer");
                for frame in host.poll(started.elapsed().as_millis() as u32) {
                    port.write_all(&frame).unwrap();
                }
                server.tick().unwrap();
                if let Ok(n) = port.read(&mut buffer) {
                    host.receive(&buffer[..n]);
                }
                match host.next_event() {
                    Some(HostEvent::SetAcknowledged { request_id, value, .. }) if request_id == id => break value,
                    Some(event @ (HostEvent::SetTimedOut { .. } | HostEvent::RequestDropped { .. })) => {
                        panic!("set {i}: {event:?}")
                    }
                    _ => {}
                }
            };
            assert_eq!(acked, wanted);
            acknowledged += 1;
        }
        assert_eq!(acknowledged, 100);
    }

    #[test]
    fn a_host_on_the_websocket_gets_the_same_stream() {
        let mut server = Server::open(&args(Some(0), true)).unwrap();
        assert!(server.pty_path().is_none());
        let url = server.ws_url().unwrap().to_string();
        let stream = TcpStream::connect(url.trim_start_matches("ws://")).unwrap();
        // The handshake needs the server's side: run it in the background.
        let client = thread::spawn(move || {
            tungstenite::client(url.as_str(), stream).map(|(ws, _)| ws).map_err(|e| e.to_string())
        });
        while !client.is_finished() {
            server.tick().unwrap();
        }
        let mut ws = client.join().unwrap().unwrap();
        ws.get_ref().set_read_timeout(Some(Duration::from_millis(1))).unwrap();
        let mut host = Host::new(HostConfig::default());
        host.connect();
        host.set("telemetry_hz", 20.0).unwrap();
        let mut exchange = |host: &mut Host, now: u32| {
            for frame in host.poll(now) {
                ws.send(WsMessage::binary(frame)).unwrap();
            }
            if let Ok(WsMessage::Binary(bytes)) = ws.read() {
                host.receive(&bytes);
            }
        };
        assert!(converse(&mut server, &mut host, &mut exchange, |host| host.device().is_some()));
        assert!(converse(&mut server, &mut host, &mut exchange, |host| host.value("telemetry_hz") == Some(20.0)));
        assert!(converse(&mut server, &mut host, &mut exchange, |host| host.telemetry().is_some()));
    }
}
