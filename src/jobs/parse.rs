//! The value parsers of the subcommands' flags (clap calls them; their messages are the CLI's).

/// `--runs`, `--strides`, `--evals`: a whole number ≥ 1.
pub fn positive_count(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("must be a whole number ≥ 1, not {s:?}")),
    }
}

/// `--seed`: a whole number in 0..=2^64−1.
pub fn seed_value(s: &str) -> Result<u64, String> {
    s.trim()
        .parse::<u64>()
        .map_err(|_| format!("must be a whole number from 0 to {}, not {s:?}", u64::MAX))
}

/// `--sampler-timeout`: finite seconds > 0.
pub fn seconds(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 && x <= 86_400.0 => Ok(x),
        _ => Err(format!(
            "must be a number of seconds in (0, 86400], not {s:?}"
        )),
    }
}

/// `--force`: a finite number of newtons ≥ 0.
pub fn force_newtons(s: &str) -> Result<f64, String> {
    let f: f64 = s
        .parse()
        .map_err(|_| format!("{s:?} is not a number of newtons"))?;
    if f.is_finite() && f >= 0.0 {
        Ok(f)
    } else {
        Err(format!("the force bound must be finite and ≥ 0 N, got {s}"))
    }
}

/// `--disturbance`: a finite number ≥ 0.
pub fn disturbance_factor(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(f) if f >= 0.0 && f.is_finite() => Ok(f),
        Ok(_) => Err(format!(
            "must be a finite number ≥ 0 (F in |d| ≤ F·δ), not {s:?}"
        )),
        Err(_) => Err(format!("not a number: {s:?}")),
    }
}
