//! Stride maps from any simulator: the sampler protocol, version 1 (`docs/sampler-protocol.md`).
//!
//! safeswitch starts the user's command once. The sampler first prints a hello line
//! `{"protocol": 1}`; then, per request, safeswitch writes one JSON line
//! `{"primitive": "G1", "z": [..], "w": [..]}` to its stdin and reads one line back:
//! `{"z_next": [..]}`, or `{"fell": "reason"}` when the robot fell (a fall is data, recorded and
//! never fitted), or `{"error": "message"}` to abort. Requests are strictly sequential. When
//! safeswitch is done it closes the sampler's stdin; the sampler should then exit.
//!
//! Floats are written with Rust's shortest round-trip formatting and parsed exactly (serde_json
//! `float_roundtrip`), so a sampler that does the same (Python's `json`, Rust's `serde_json`)
//! computes on exactly the z safeswitch meant and returns exactly the value it computed.
//!
//! Everything else is an error that stops the run (no output is written): a sampler that cannot
//! be started, exits or closes its stdout early, prints something that is not a protocol line,
//! answers with a non-finite number or a `z_next` of the wrong dimension, or does not answer
//! within the timeout (then it is killed). Only std is used: one thread reads the sampler's
//! stdout into a channel, and `recv_timeout` bounds every wait.

pub mod library;

use serde_json::Value;
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::Mutex;
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

/// The protocol version this safeswitch speaks.
pub const PROTOCOL: u64 = 1;

/// The longest line read from a sampler (a longer one is garbage).
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// Why the sampler could not be used. Each message names what went wrong.
#[derive(Debug, thiserror::Error)]
pub enum SamplerError {
    #[error("the sampler command is empty")]
    EmptyCommand,
    #[error("the sampler command {0:?} has an unterminated quote")]
    Quote(String),
    #[error("cannot start the sampler `{command}`: {source}")]
    Spawn {
        command: String,
        source: std::io::Error,
    },
    #[error("the sampler exited early, before answering {what} ({status})")]
    Exited { what: String, status: String },
    #[error(
        "the sampler did not answer {what} within {seconds} s (--sampler-timeout); it was stopped"
    )]
    Timeout { what: String, seconds: f64 },
    #[error("the sampler printed garbage in answer to {what}: {why}; the line was {line:?}")]
    Garbage {
        what: String,
        why: String,
        line: String,
    },
    #[error("the sampler answered {what} with a non-finite number (NaN or infinite): {line:?}")]
    NonFinite { what: String, line: String },
    #[error(
        "the sampler answered {what} with a z_next of dimension {got}; the library's state dimension is {want}"
    )]
    Dimension {
        what: String,
        got: usize,
        want: usize,
    },
    #[error(
        "the sampler speaks protocol {got}; this safeswitch speaks protocol {PROTOCOL} (docs/sampler-protocol.md)"
    )]
    Protocol { got: String },
    #[error("the sampler reported an error for {what}: {message}")]
    Reported { what: String, message: String },
    #[error("cannot write to the sampler: {0}")]
    Write(std::io::Error),
}

/// Splits a command line into words: whitespace separates, '…' and "…" quote, `\` escapes the
/// next character (outside single quotes). No shell is involved.
pub fn split_command(cmd: &str) -> Result<Vec<String>, SamplerError> {
    let mut words = Vec::new();
    let mut word = String::new();
    let mut in_word = false;
    let mut chars = cmd.chars();
    while let Some(c) = chars.next() {
        match c {
            '\'' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('\'') => break,
                        Some(x) => word.push(x),
                        None => return Err(SamplerError::Quote(cmd.into())),
                    }
                }
            }
            '"' => {
                in_word = true;
                loop {
                    match chars.next() {
                        Some('"') => break,
                        Some('\\') => match chars.next() {
                            Some(x) => word.push(x),
                            None => return Err(SamplerError::Quote(cmd.into())),
                        },
                        Some(x) => word.push(x),
                        None => return Err(SamplerError::Quote(cmd.into())),
                    }
                }
            }
            '\\' => {
                in_word = true;
                if let Some(x) = chars.next() {
                    word.push(x);
                }
            }
            c if c.is_whitespace() => {
                if in_word {
                    words.push(std::mem::take(&mut word));
                    in_word = false;
                }
            }
            c => {
                in_word = true;
                word.push(c);
            }
        }
    }
    if in_word {
        words.push(word);
    }
    if words.is_empty() {
        return Err(SamplerError::EmptyCommand);
    }
    Ok(words)
}

/// One answer of the sampler.
#[derive(Clone, Debug, PartialEq)]
pub enum Answer {
    Next(Vec<f64>),
    Fell(String),
}

/// What the reader thread sends: a line, the end of the stream, or a read error.
enum Line {
    Text(String),
    End,
    Failed(String),
}

struct Channel {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<Line>,
    requests: u64,
}

/// A running sampler. Requests from several threads are served one at a time.
pub struct Sampler {
    command: String,
    timeout: Duration,
    state_dim: usize,
    channel: Mutex<Option<Channel>>,
    failure: Mutex<Option<String>>,
}

fn reader_thread(stdout: impl Read + Send + 'static) -> Receiver<Line> {
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        let mut r = BufReader::new(stdout);
        loop {
            let mut buf = Vec::new();
            let read = (&mut r)
                .take(MAX_LINE_BYTES as u64 + 1)
                .read_until(b'\n', &mut buf);
            let line = match read {
                Ok(0) => Line::End,
                Ok(_) if buf.len() > MAX_LINE_BYTES => {
                    Line::Failed(format!("a line longer than {MAX_LINE_BYTES} bytes"))
                }
                Ok(_) => match String::from_utf8(buf) {
                    Ok(s) => Line::Text(s.trim_end_matches(['\n', '\r']).to_string()),
                    Err(_) => Line::Failed("a line that is not UTF-8".into()),
                },
                Err(e) => Line::Failed(format!("reading its stdout failed: {e}")),
            };
            let stop = !matches!(line, Line::Text(_));
            if tx.send(line).is_err() || stop {
                return;
            }
        }
    });
    rx
}

/// A line shortened for a message.
fn excerpt(line: &str) -> String {
    if line.chars().count() <= 200 {
        line.to_string()
    } else {
        format!("{}…", line.chars().take(200).collect::<String>())
    }
}

/// Whether a line that is not JSON spells a non-finite number (Python's `json` writes `NaN`
/// and `Infinity`; an exponent beyond f64 overflows).
fn spells_non_finite(line: &str) -> bool {
    if line.contains("NaN") || line.contains("Infinity") || line.contains("inf") {
        return true;
    }
    // an exponent of three or more digits (1e400)
    let b = line.as_bytes();
    b.windows(4).any(|w| {
        (w[0] == b'e' || w[0] == b'E')
            && w[1..].iter().all(|c| c.is_ascii_digit() || *c == b'+')
            && w[1..].iter().filter(|c| c.is_ascii_digit()).count() >= 3
    }) || b.windows(5).any(|w| {
        (w[0] == b'e' || w[0] == b'E')
            && (w[1] == b'+' || w[1] == b'-')
            && w[2..].iter().all(u8::is_ascii_digit)
    })
}

/// Parses one answer line (see the module docs).
pub fn parse_answer(line: &str, what: &str, state_dim: usize) -> Result<Answer, SamplerError> {
    let garbage = |why: &str| SamplerError::Garbage {
        what: what.into(),
        why: why.into(),
        line: excerpt(line),
    };
    let v: Value = match serde_json::from_str(line) {
        Ok(v) => v,
        Err(e) => {
            return Err(if spells_non_finite(line) {
                SamplerError::NonFinite {
                    what: what.into(),
                    line: excerpt(line),
                }
            } else {
                garbage(&format!("not JSON ({e})"))
            });
        }
    };
    let Some(obj) = v.as_object() else {
        return Err(garbage("not a JSON object"));
    };
    if let Some(m) = obj.get("error") {
        return Err(SamplerError::Reported {
            what: what.into(),
            message: m.as_str().map_or_else(|| m.to_string(), str::to_string),
        });
    }
    if let Some(r) = obj.get("fell") {
        let reason = r
            .as_str()
            .ok_or_else(|| garbage("\"fell\" must be a string"))?;
        return Ok(Answer::Fell(reason.to_string()));
    }
    let Some(z) = obj.get("z_next") else {
        return Err(garbage(
            "expected {\"z_next\": [..]} or {\"fell\": \"reason\"}",
        ));
    };
    let items = z
        .as_array()
        .ok_or_else(|| garbage("\"z_next\" must be an array of numbers"))?;
    let mut out = Vec::with_capacity(items.len());
    for x in items {
        let f = x
            .as_f64()
            .ok_or_else(|| garbage("\"z_next\" must be an array of numbers"))?;
        if !f.is_finite() {
            return Err(SamplerError::NonFinite {
                what: what.into(),
                line: excerpt(line),
            });
        }
        out.push(f);
    }
    if out.len() != state_dim {
        return Err(SamplerError::Dimension {
            what: what.into(),
            got: out.len(),
            want: state_dim,
        });
    }
    Ok(Answer::Next(out))
}

impl Channel {
    /// The next line within `timeout`, or why not (the child is killed on a timeout).
    fn next_line(&mut self, timeout: Duration, what: &str) -> Result<String, SamplerError> {
        match self.lines.recv_timeout(timeout) {
            Ok(Line::Text(s)) => Ok(s),
            Ok(Line::Failed(why)) => Err(SamplerError::Garbage {
                what: what.into(),
                why,
                line: String::new(),
            }),
            Ok(Line::End) | Err(RecvTimeoutError::Disconnected) => Err(SamplerError::Exited {
                what: what.into(),
                status: self.exit_status(timeout),
            }),
            Err(RecvTimeoutError::Timeout) => {
                let _ = self.child.kill();
                let _ = self.child.wait();
                Err(SamplerError::Timeout {
                    what: what.into(),
                    seconds: timeout.as_secs_f64(),
                })
            }
        }
    }

    /// The child's exit status once its stdout closed (waiting at most `timeout`; a child
    /// that closed its stdout but keeps running is killed).
    fn exit_status(&mut self, timeout: Duration) -> String {
        let start = Instant::now();
        loop {
            match self.child.try_wait() {
                Ok(Some(s)) => return s.to_string(),
                Ok(None) if start.elapsed() < timeout => {
                    std::thread::sleep(Duration::from_millis(5));
                }
                Ok(None) => {
                    let _ = self.child.kill();
                    let _ = self.child.wait();
                    return "it closed its stdout and was stopped".into();
                }
                Err(e) => return format!("its status is unknown: {e}"),
            }
        }
    }

    fn stop(&mut self, timeout: Duration) {
        drop(self.stdin.take());
        let start = Instant::now();
        while start.elapsed() < timeout {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Sampler {
    /// Starts `command` (split by [`split_command`]) and reads its hello line.
    pub fn start(
        command: &str,
        state_dim: usize,
        timeout: Duration,
    ) -> Result<Sampler, SamplerError> {
        let argv = split_command(command)?;
        let mut child = Command::new(&argv[0])
            .args(&argv[1..])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|source| SamplerError::Spawn {
                command: command.into(),
                source,
            })?;
        let stdin = child.stdin.take();
        let stdout = child.stdout.take().expect("stdout is piped");
        let mut ch = Channel {
            child,
            stdin,
            lines: reader_thread(stdout),
            requests: 0,
        };
        let hello = "the hello line {\"protocol\": 1}";
        let line = match ch.next_line(timeout, hello) {
            Ok(l) => l,
            Err(e) => {
                ch.stop(Duration::ZERO);
                return Err(e);
            }
        };
        let got = serde_json::from_str::<Value>(&line)
            .ok()
            .and_then(|v| v.get("protocol").cloned());
        match got {
            Some(Value::Number(n)) if n.as_u64() == Some(PROTOCOL) => {}
            other => {
                ch.stop(Duration::ZERO);
                return Err(match other {
                    Some(v) => SamplerError::Protocol { got: v.to_string() },
                    None => SamplerError::Garbage {
                        what: hello.into(),
                        why: "no \"protocol\" field".into(),
                        line: excerpt(&line),
                    },
                });
            }
        }
        Ok(Sampler {
            command: command.into(),
            timeout,
            state_dim,
            channel: Mutex::new(Some(ch)),
            failure: Mutex::new(None),
        })
    }

    pub fn command(&self) -> &str {
        &self.command
    }

    /// One request. After an error the sampler is stopped and every later request fails
    /// with the first error.
    pub fn eval(&self, primitive: &str, z: &[f64], w: &[f64]) -> Result<Answer, String> {
        let mut guard = self.channel.lock().unwrap_or_else(|p| p.into_inner());
        let Some(ch) = guard.as_mut() else {
            return Err(self
                .failure()
                .unwrap_or_else(|| "the sampler stopped".into()));
        };
        ch.requests += 1;
        let what = format!(
            "request {} (primitive {primitive:?}, z = {z:?})",
            ch.requests
        );
        let result = (|| {
            let request = serde_json::json!({"primitive": primitive, "z": z, "w": w});
            let stdin = ch.stdin.as_mut().expect("open while running");
            let mut line = serde_json::to_vec(&request).expect("a request serialises");
            line.push(b'\n');
            if let Err(e) = stdin.write_all(&line).and_then(|()| stdin.flush()) {
                // a sampler that exited makes the write fail: say that, not the pipe error
                return Err(if e.kind() == std::io::ErrorKind::BrokenPipe {
                    SamplerError::Exited {
                        what: what.clone(),
                        status: ch.exit_status(self.timeout),
                    }
                } else {
                    SamplerError::Write(e)
                });
            }
            let answer = ch.next_line(self.timeout, &what)?;
            parse_answer(&answer, &what, self.state_dim)
        })();
        match result {
            Ok(a) => Ok(a),
            Err(e) => {
                let msg = e.to_string();
                let mut ch = guard.take().expect("running");
                ch.stop(Duration::ZERO);
                let mut f = self.failure.lock().unwrap_or_else(|p| p.into_inner());
                if f.is_none() {
                    *f = Some(msg.clone());
                }
                Err(msg)
            }
        }
    }

    /// The first protocol error, if the sampler broke.
    pub fn failure(&self) -> Option<String> {
        self.failure
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
    }

    /// `Err(the first protocol error)` once the sampler broke.
    pub fn health(&self) -> Result<(), String> {
        match self.failure() {
            Some(f) => Err(f),
            None => Ok(()),
        }
    }

    /// Closes the sampler's stdin and waits (at most the timeout) for it to exit.
    pub fn finish(&self) {
        let mut guard = self.channel.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(mut ch) = guard.take() {
            ch.stop(self.timeout);
        }
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        self.finish();
    }
}

/// The sampler side of the protocol, for samplers written in Rust (`examples/biped_sampler.rs`):
/// prints the hello line, then answers each request line with `answer(primitive, z, w)` —
/// `Ok(Answer::Next(z_next))`, `Ok(Answer::Fell(reason))`, or `Err(message)` for a request it
/// cannot serve (an unknown primitive, say: sent as `{"error": …}`, which stops safeswitch)
/// — until `input` ends. A request that cannot be parsed is answered with `{"error": …}`.
pub fn serve<R: BufRead, W: Write>(
    input: R,
    mut output: W,
    mut answer: impl FnMut(&str, &[f64], &[f64]) -> Result<Answer, String>,
) -> std::io::Result<()> {
    writeln!(output, "{}", serde_json::json!({ "protocol": PROTOCOL }))?;
    output.flush()?;
    for line in input.lines() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        let reply = match parse_request(&line) {
            Ok((p, z, w)) => match answer(&p, &z, &w) {
                Ok(Answer::Next(z_next)) => serde_json::json!({ "z_next": z_next }),
                Ok(Answer::Fell(reason)) => serde_json::json!({ "fell": reason }),
                Err(e) => serde_json::json!({ "error": e }),
            },
            Err(e) => serde_json::json!({ "error": e }),
        };
        writeln!(output, "{reply}")?;
        output.flush()?;
    }
    Ok(())
}

/// A request line: the primitive's name, z and w.
pub fn parse_request(line: &str) -> Result<(String, Vec<f64>, Vec<f64>), String> {
    let v: Value = serde_json::from_str(line).map_err(|e| format!("not JSON: {e}"))?;
    let p = v["primitive"]
        .as_str()
        .ok_or("no \"primitive\" string")?
        .to_string();
    let nums = |key: &str| -> Result<Vec<f64>, String> {
        v[key]
            .as_array()
            .ok_or(format!("no \"{key}\" array"))?
            .iter()
            .map(|x| x.as_f64().ok_or(format!("\"{key}\" holds a non-number")))
            .collect()
    };
    Ok((p, nums("z")?, nums("w")?))
}
