//! The jobs behind the `safeswitch` subcommands, one module per job (issue 14, item 3).
//!
//! Each job takes its options (the same struct the CLI parses, so the Rust API offers exactly
//! what the CLI does), does the work — reading, computing, writing files atomically — and
//! returns a report: a [`Report`], which prints as the command's text (`Display`) and
//! serialises as its `--json` document (serde). The binary only parses arguments, calls a job
//! and prints its report.
//!
//! What a job says *while* it works (which library it certifies, the run-time estimate before a
//! long batch, the verification that precedes a simulation) goes to a [`Progress`] as it
//! happens, so the text reads in order even when the work takes minutes; the report is what
//! follows. The command's text is the progress lines, then the report.

pub mod biped;
pub mod certify;
pub mod examples;
pub mod keygen;
pub mod leader;
pub mod parse;
pub mod roa;
pub mod simulate;
pub mod verify;

use serde::Serialize;
use std::fmt::Display;
use std::sync::Mutex;

/// A job's result: the text the command prints (`Display`, every line ending in a newline)
/// and its `--json` document (`Serialize`).
pub trait Report: Display + Serialize {
    /// Why the command fails although the report is complete (it is printed, then the command
    /// exits non-zero with this message): an escape inside the certificate, a fall.
    fn failure(&self) -> Option<String> {
        None
    }
}

/// Where a job says what it is doing while it works.
pub trait Progress: Sync {
    /// A line of the command's text said before the report (the CLI prints it on stdout, or on
    /// stderr with `--json`).
    fn line(&self, text: &str);
    /// A diagnostic for a human (the CLI prints it on stderr in either mode).
    fn note(&self, text: &str) {
        eprintln!("{text}");
    }
    /// A batch of `total` runs starts.
    fn runs_started(&self, _total: usize) {}
    /// `done` runs of the batch have finished.
    fn runs_done(&self, _done: usize) {}
    /// The batch has finished.
    fn runs_finished(&self) {}
}

/// Says nothing.
pub struct Quiet;

impl Progress for Quiet {
    fn line(&self, _text: &str) {}
    fn note(&self, _text: &str) {}
}

/// Collects the lines (notes still go to stderr).
impl Progress for Mutex<Vec<String>> {
    fn line(&self, text: &str) {
        self.lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .push(text.to_string());
    }
}

/// The CLI's progress: lines on stdout (on stderr when stdout carries `--json`), notes on
/// stderr, and a progress bar for batches of runs on a terminal (stderr; hidden elsewhere, the
/// summary line after the batch says what was run and how fast).
pub struct Console {
    pub json: bool,
    bar: Mutex<Option<indicatif::ProgressBar>>,
}

impl Console {
    pub fn new(json: bool) -> Self {
        Console {
            json,
            bar: Mutex::new(None),
        }
    }
}

impl Progress for Console {
    fn line(&self, text: &str) {
        if self.json {
            eprintln!("{text}");
        } else {
            println!("{text}");
        }
    }
    fn runs_started(&self, total: usize) {
        let bar = run_progress_bar(total as u64);
        *self
            .bar
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner) = Some(bar);
    }
    fn runs_done(&self, done: usize) {
        if let Some(b) = self
            .bar
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .as_ref()
        {
            b.set_position(done as u64);
        }
    }
    fn runs_finished(&self) {
        if let Some(b) = self
            .bar
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .take()
        {
            b.finish_and_clear();
        }
    }
}

/// Progress of a batch of runs on a terminal (stderr): rate and ETA, redrawn every second;
/// hidden off a terminal.
fn run_progress_bar(runs: u64) -> indicatif::ProgressBar {
    use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let style = ProgressStyle::with_template(
        "[{bar:40}] {pos}/{len} runs, {per_sec}, {elapsed_precise} elapsed, eta {eta}",
    )
    .map(|s| s.progress_chars("=> "))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    let bar =
        ProgressBar::with_draw_target(Some(runs), ProgressDrawTarget::stderr()).with_style(style);
    bar.enable_steady_tick(std::time::Duration::from_secs(1));
    bar
}

/// Every output path is checked before any work: its directory exists and is writable (so an
/// unwritable `--out` is not found after the whole computation).
pub(crate) fn check_outputs<'a>(
    outs: impl IntoIterator<Item = &'a std::path::Path>,
) -> anyhow::Result<()> {
    for out in outs {
        crate::io::check_output_dir(out).map_err(anyhow::Error::msg)?;
    }
    Ok(())
}

/// Eigenvalues `(re, im)` as `0.1234` or `0.1234+0.0567i`.
pub(crate) fn fmt_eigenvalues(e: &[(f64, f64)]) -> Vec<String> {
    e.iter()
        .map(|(re, im)| {
            if im.abs() < 1e-12 {
                format!("{re:.4}")
            } else {
                format!("{re:.4}{im:+.4}i")
            }
        })
        .collect()
}

/// `0.35 ms`, `12.4 s`, `3 min 20 s`, `2 h 05 min`.
pub(crate) fn fmt_seconds(s: f64) -> String {
    if s < 1.0 {
        format!("{:.2} ms", 1e3 * s)
    } else if s < 60.0 {
        format!("{s:.1} s")
    } else if s < 3600.0 {
        format!("{} min {:02} s", (s / 60.0) as u64, (s % 60.0) as u64)
    } else {
        format!(
            "{} h {:02} min",
            (s / 3600.0) as u64,
            ((s % 3600.0) / 60.0) as u64
        )
    }
}

/// Comma-separated finite numbers, named by the flag they came from.
pub(crate) fn parse_floats(what: &str, text: &str) -> anyhow::Result<Vec<f64>> {
    text.split(',')
        .map(|t| {
            use anyhow::Context;
            let v: f64 = t
                .trim()
                .parse()
                .with_context(|| format!("{what}: `{}` is not a number", t.trim()))?;
            if !v.is_finite() {
                anyhow::bail!("{what}: `{}` is not finite", t.trim());
            }
            Ok(v)
        })
        .collect()
}

/// An exact rational as `"p/q"` (or `"p"`), the certificate's notation.
pub(crate) fn exact(x: &num_rational::BigRational) -> String {
    x.to_string()
}
