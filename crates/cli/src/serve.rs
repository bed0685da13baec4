//! `glidewright serve`: a static file server for the browser designer. A few lines over
//! tiny_http instead of a Python one-liner, so MIME types (application/wasm above all) are
//! exactly right and the models folder is served beside the page.

use std::path::{Component, Path, PathBuf};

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
    let server = tiny_http::Server::http(&addr).map_err(|e| anyhow!("cannot listen on {addr}: {e}"))?;
    println!("Glidewright designer: http://{addr}/");
    for request in server.incoming_requests() {
        let file = resolve(request.url(), www, models).filter(|p| p.is_file());
        let response = match file.and_then(|p| std::fs::read(&p).ok().map(|b| (p, b))) {
            Some((p, bytes)) => tiny_http::Response::from_data(bytes)
                .with_header(tiny_http::Header::from_bytes("Content-Type", mime(&p)).expect("valid header"))
                .with_header(tiny_http::Header::from_bytes("Cache-Control", "no-cache").expect("valid header")),
            None => tiny_http::Response::from_string("not found").with_status_code(404),
        };
        // Written on a thread of its own: a client that stops reading (a tab in the background
        // stalls its downloads) blocks only its own response, never the next tab's.
        std::thread::spawn(move || {
            let _ = request.respond(response);
        });
    }
    Ok(())
}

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
}
