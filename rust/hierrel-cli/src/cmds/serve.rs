//! `hierrel serve`: the persistent engine (docs/serve.md). Requests arrive as JSON
//! lines on stdin and are answered as JSON lines on stdout; loaded models and mesh
//! libraries stay in memory between requests. A generate request runs the same
//! function as `hierrel generate` ([`run_request`]), so its rooms, files and error
//! messages are the command's.

use super::generate::{run_request, ModelCache, RequestOrigin};
use crate::common::{device, error_report, set_threads};
use anyhow::{anyhow, bail, Result};
use hierrel_config::request::GenerateRequest;
use hierrel_scene::io as sio;
use serde::Deserialize;
use serde_json::{json, Value};
use std::collections::HashMap;
use std::io::{BufRead, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

/// The protocol version answered by `version`.
pub const PROTOCOL: u32 = 1;
/// Longest message line, bytes (a request with thousands of given objects fits).
pub const MAX_LINE: usize = 64 << 20;

/// The arguments of `hierrel serve`.
#[derive(clap::Args)]
pub struct ServeArgs {
    /// libtorch threads [default: the cores not busy at start, from the load average].
    #[arg(long)]
    threads: Option<usize>,
    /// Sample on CPU even when a GPU is visible.
    #[arg(long)]
    cpu: bool,
}

/// One message line.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Message {
    /// Read by [`parse_message`] before the rest (an answer carries it even when the
    /// message is malformed); declared so `deny_unknown_fields` accepts it.
    #[serde(default)]
    #[allow(dead_code)]
    id: Value,
    op: String,
    #[serde(default)]
    request: Option<Value>,
    #[serde(default)]
    rooms: Option<Vec<Value>>,
    #[serde(default)]
    out: Option<PathBuf>,
    #[serde(default)]
    library: Option<PathBuf>,
    #[serde(default)]
    retrieval: Option<String>,
}

/// What the stdin reader hands the engine.
enum Line {
    Text(Vec<u8>),
    TooLong,
}

/// Reads message lines (at most [`MAX_LINE`] bytes each) until end of input.
fn read_lines(tx: mpsc::Sender<Line>) {
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    loop {
        let mut buf = Vec::new();
        let n = match (&mut input).take(MAX_LINE as u64 + 1).read_until(b'\n', &mut buf) {
            Ok(n) => n,
            Err(_) => return,
        };
        if n == 0 {
            return;
        }
        let line = if buf.len() > MAX_LINE && buf.last() != Some(&b'\n') {
            // Skip the rest of the over-long line.
            let mut rest = Vec::new();
            loop {
                rest.clear();
                match (&mut input).take(1 << 20).read_until(b'\n', &mut rest) {
                    Ok(0) | Err(_) => break,
                    Ok(_) if rest.last() == Some(&b'\n') => break,
                    Ok(_) => {}
                }
            }
            Line::TooLong
        } else {
            Line::Text(buf)
        };
        if tx.send(line).is_err() {
            return;
        }
    }
}

/// Writes one answer line; `false` when stdout is gone (the client left).
fn answer(v: &Value) -> bool {
    let mut out = std::io::stdout().lock();
    writeln!(out, "{v}").and_then(|_| out.flush()).is_ok()
}

/// The engine's state between requests.
struct Engine {
    models: ModelCache,
    libraries: HashMap<Option<PathBuf>, hierrel_mesh::Library>,
}

impl Engine {
    fn library(&mut self, dir: Option<&Path>) -> Result<&hierrel_mesh::Library> {
        let key = dir.map(Path::to_path_buf);
        if !self.libraries.contains_key(&key) {
            let lib = match dir {
                Some(d) => {
                    let (lib, warnings) = hierrel_mesh::Library::open(d).map_err(anyhow::Error::msg)?;
                    for w in warnings {
                        eprintln!("warning: {w}");
                    }
                    lib
                }
                None => hierrel_mesh::Library::procedural(),
            };
            self.libraries.insert(key.clone(), lib);
        }
        self.libraries.get(&key).ok_or_else(|| anyhow!("library not loaded"))
    }

    /// Handles one message: its result's fields (progress answers go out as they come).
    fn handle(&mut self, id: &Value, m: Message) -> Result<Value> {
        match m.op.as_str() {
            "version" => Ok(json!({"version": env!("CARGO_PKG_VERSION"), "protocol": PROTOCOL})),
            "shutdown" => Ok(json!({})),
            "generate" => {
                let Some(req) = m.request else { bail!("request: expected the generation request of op 'generate'") };
                let r = GenerateRequest::from_value(Path::new("request"), req)?;
                let origin = RequestOrigin { prefix: "request: ".into(), flags: false };
                let mut progress = |done: usize, total: usize| {
                    answer(&json!({"id": id, "type": "progress", "done": done, "total": total}));
                };
                let done = run_request(&r, &origin, &mut self.models, &mut progress)?;
                // The documents exactly as `hierrel generate` writes them (f32 numbers in
                // their shortest form), parsed back so they travel inside one line.
                let rooms = done
                    .scenes
                    .iter()
                    .map(|s| serde_json::from_str::<Value>(&sio::scene_to_json(s)))
                    .collect::<Result<Vec<_>, _>>()?;
                let mut res = json!({"rooms": rooms, "settle": done.settle, "seconds": done.seconds});
                if let Some(out) = &r.out {
                    res["out"] = json!(out);
                }
                Ok(res)
            }
            "export" => {
                let Some(rooms) = m.rooms else { bail!("rooms: expected the scene documents of op 'export'") };
                let Some(out) = m.out else { bail!("out: expected the folder op 'export' writes into") };
                let mut scenes = Vec::with_capacity(rooms.len());
                for (i, v) in rooms.into_iter().enumerate() {
                    scenes.push(sio::scene_from_value(Path::new(&format!("rooms[{i}]")), v)?);
                }
                let stems = sio::file_stems(scenes.iter().map(|s| s.id.as_str())).map_err(|e| anyhow!("rooms: {e}"))?;
                let retrieval = match m.retrieval.as_deref() {
                    Some(r) => r.parse().map_err(|e| anyhow!("retrieval: {e}"))?,
                    None => hierrel_mesh::RetrievalMode::Feature,
                };
                let lib = self.library(m.library.as_deref())?;
                std::fs::create_dir_all(&out).map_err(|e| anyhow!("creating {}: {e}", out.display()))?;
                let mut files = Vec::new();
                for (s, stem) in scenes.iter().zip(&stems) {
                    let (bytes, report) = hierrel_mesh::export::export_glb(s, lib, retrieval);
                    for w in &report.warnings {
                        eprintln!("warning: {}: {w}", s.id);
                    }
                    let path = out.join(format!("{stem}.glb"));
                    sio::atomic_write(&path, &bytes)?;
                    files.push(path);
                }
                Ok(json!({ "files": files }))
            }
            other => bail!("op: expected generate, export, version or shutdown, found '{other}'"),
        }
    }
}

/// Answers message lines from stdin until end of input, `shutdown`, a signal or the
/// client leaving.
pub fn run(a: ServeArgs) -> Result<()> {
    set_threads(a.threads)?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(|e| anyhow!("installing a signal handler: {e}"))?;
    }
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || read_lines(tx));
    let mut engine = Engine { models: ModelCache::new(device(a.cpu)), libraries: HashMap::new() };
    while !stop.load(Ordering::SeqCst) {
        let line = match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(l) => l,
            Err(mpsc::RecvTimeoutError::Timeout) => continue,
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        };
        let text = match line {
            Line::Text(t) => t,
            Line::TooLong => {
                let msg = format!("message: expected a line of at most {MAX_LINE} bytes");
                if !answer(&json!({"id": null, "type": "error", "message": msg})) {
                    break;
                }
                continue;
            }
        };
        if text.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        let (id, parsed) = parse_message(&text);
        let (reply, shutdown) = match parsed {
            Err(msg) => (json!({"id": id, "type": "error", "message": msg}), false),
            Ok(m) => {
                let shutdown = m.op == "shutdown";
                match engine.handle(&id, m) {
                    Ok(mut res) => {
                        res["id"] = id.clone();
                        res["type"] = json!("result");
                        (res, shutdown)
                    }
                    Err(e) => (json!({"id": id, "type": "error", "message": error_report(&e)}), false),
                }
            }
        };
        if !answer(&reply) || shutdown {
            break;
        }
    }
    Ok(())
}

/// The message's `id` (when it can be read) and the message, or what is wrong with it.
fn parse_message(text: &[u8]) -> (Value, Result<Message, String>) {
    let v: Value = match serde_json::from_slice(text) {
        Ok(v) => v,
        Err(e) => return (Value::Null, Err(format!("message: expected one JSON object per line: {e}"))),
    };
    let Some(obj) = v.as_object() else {
        return (Value::Null, Err("message: expected a JSON object with 'op'".into()));
    };
    let id = obj.get("id").cloned().unwrap_or(Value::Null);
    let m = serde_json::from_value::<Message>(v).map_err(|e| format!("message: {e}"));
    (id, m)
}
