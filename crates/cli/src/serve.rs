//! `glidewright serve`: a static file server for the browser designer on this machine, so MIME
//! types (application/wasm above all) are exactly right and the models folder is served beside
//! the page.
//!
//! Written on `std::net` rather than a crate: it answers GETs of files, one request per
//! connection, and that is all it must do. It was tiny_http 0.12, whose worker pool can lose a
//! wake-up when connections arrive together and then holds a new connection's requests until
//! some other keep-alive connection closes (it cannot send `Connection: close`): a second
//! browser tab then waited minutes for a script, and the browser tests timed out on it now and
//! then. The servers that do keep-alive right (hyper and those on it) bring an async runtime
//! into the lab's binary for a page served on localhost.

use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::net::{TcpListener, TcpStream};
use std::path::{Component, Path, PathBuf};
use std::time::Duration;

use anyhow::{anyhow, Result};

/// MIME type by file extension.
pub fn mime(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()).unwrap_or("") {
        "html" => "text/html; charset=utf-8",
        "js" | "mjs" => "text/javascript; charset=utf-8",
        "wasm" => "application/wasm",
        "css" => "text/css; charset=utf-8",
        "json" => "application/json",
        "md" => "text/markdown; charset=utf-8",
        "csv" => "text/csv; charset=utf-8",
        "svg" => "image/svg+xml",
        "webmanifest" => "application/manifest+json",
        "png" => "image/png",
        "ico" => "image/x-icon",
        "safetensors" | "stl" => "application/octet-stream",
        _ => "application/octet-stream",
    }
}

/// Maps a URL path to a file under `www` (or `models` for /models/...), refusing `..`.
pub fn resolve(url: &str, www: &Path, models: &Path) -> Option<PathBuf> {
    let path = url.split(['?', '#']).next().unwrap_or("/");
    let (root, rest) = match path.strip_prefix("/models/") {
        Some(rest) => (models, rest),
        None => (www, path.trim_start_matches('/')),
    };
    let rel = Path::new(rest);
    if rel.components().any(|c| !matches!(c, Component::Normal(_))) {
        return None;
    }
    let mut full = root.join(rel);
    if full.is_dir() || rest.is_empty() {
        full = full.join("index.html");
    }
    Some(full)
}

pub fn serve(www: &Path, models: &Path, port: u16) -> Result<()> {
    if !www.join("index.html").is_file() {
        return Err(anyhow!("{} has no index.html", www.display()));
    }
    let addr = format!("127.0.0.1:{port}");
    let listener = TcpListener::bind(&addr).map_err(|e| anyhow!("cannot listen on {addr}: {e}"))?;
    println!("Glidewright designer: http://{addr}/");
    serve_on(&listener, www, models);
    Ok(())
}

/// Answers every connection to `listener`, each on a thread of its own.
fn serve_on(listener: &TcpListener, www: &Path, models: &Path) {
    for stream in listener.incoming() {
        let Ok(stream) = stream else { continue };
        let (www, models) = (www.to_path_buf(), models.to_path_buf());
        // A thread per connection: a client that stops reading (a tab in the background
        // stalls its downloads) holds up only its own.
        std::thread::spawn(move || {
            let _ = answer(stream, &www, &models);
        });
    }
}

/// Answers one request on `stream` and closes it. One request per connection, on purpose: the
/// browser opens a connection per file it fetches at once, and none ever waits behind another.
fn answer(mut stream: TcpStream, www: &Path, models: &Path) -> std::io::Result<()> {
    stream.set_read_timeout(Some(Duration::from_secs(30)))?;
    let mut reader = BufReader::new(stream.try_clone()?).take(MAX_HEAD);
    let mut request_line = String::new();
    reader.read_line(&mut request_line)?;
    // The headers are read (and ignored) so the client sees its request taken whole.
    let mut header = String::new();
    while reader.read_line(&mut header)? > 0 && !header.trim_end().is_empty() {
        header.clear();
    }
    let mut words = request_line.split_whitespace();
    let (method, target) = (words.next().unwrap_or(""), words.next().unwrap_or(""));
    let file = resolve(target, www, models).filter(|p| p.is_file());
    let (status, mime, body) = match (method, file.and_then(|p| std::fs::read(&p).ok().map(|b| (p, b)))) {
        ("GET" | "HEAD", Some((p, bytes))) => ("200 OK", mime(&p), bytes),
        ("GET" | "HEAD", None) => ("404 Not Found", "text/plain; charset=utf-8", b"not found".to_vec()),
        _ => ("405 Method Not Allowed", "text/plain; charset=utf-8", b"GET or HEAD only".to_vec()),
    };
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {mime}\r\nContent-Length: {}\r\nCache-Control: no-cache\r\nConnection: close\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes())?;
    if method != "HEAD" {
        stream.write_all(&body)?;
    }
    stream.flush()
}

/// The most a request's line and headers may take: the page's requests take under 1 kB.
const MAX_HEAD: u64 = 64 * 1024;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_resolve_under_their_roots_only() {
        let (w, m) = (Path::new("/srv/www"), Path::new("/srv/models"));
        assert_eq!(resolve("/pkg/app.wasm?x=1", w, m), Some(PathBuf::from("/srv/www/pkg/app.wasm")));
        assert_eq!(resolve("/models/base-shapes.json", w, m), Some(PathBuf::from("/srv/models/base-shapes.json")));
        assert_eq!(resolve("/", w, m), Some(PathBuf::from("/srv/www/index.html")));
        assert_eq!(resolve("/../etc/passwd", w, m), None);
        assert_eq!(resolve("/models/../../etc/passwd", w, m), None);
        assert_eq!(mime(Path::new("a.wasm")), "application/wasm");
    }

    fn get(port: u16, request: &str) -> String {
        let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
        s.write_all(request.as_bytes()).unwrap();
        let mut out = String::new();
        s.read_to_string(&mut out).unwrap();
        out
    }

    #[test]
    fn every_connection_is_answered_even_beside_idle_ones() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("index.html"), "<p>hi</p>").unwrap();
        std::fs::write(dir.path().join("app.wasm"), [0u8, 97, 115, 109]).unwrap();
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        let (www, models) = (dir.path().to_path_buf(), dir.path().join("models"));
        std::thread::spawn(move || serve_on(&listener, &www, &models));
        // Connections a browser keeps open and idle, as tiny_http once queued new ones behind.
        let idle: Vec<TcpStream> = (0..8).map(|_| TcpStream::connect(("127.0.0.1", port)).unwrap()).collect();
        let page = get(port, "GET / HTTP/1.1\r\nHost: x\r\nConnection: keep-alive\r\n\r\n");
        assert!(page.starts_with("HTTP/1.1 200 OK\r\n") && page.ends_with("\r\n\r\n<p>hi</p>"), "{page}");
        assert!(page.contains("Content-Length: 9\r\n") && page.contains("Connection: close\r\n"));
        let wasm = get(port, "HEAD /app.wasm?v=2 HTTP/1.1\r\n\r\n");
        assert!(wasm.contains("Content-Type: application/wasm\r\n") && wasm.ends_with("\r\n\r\n"), "{wasm}");
        assert!(get(port, "GET /../secret HTTP/1.1\r\n\r\n").starts_with("HTTP/1.1 404 "));
        assert!(get(port, "POST / HTTP/1.1\r\n\r\n").starts_with("HTTP/1.1 405 "));
        drop(idle);
    }
}
