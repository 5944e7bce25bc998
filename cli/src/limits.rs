//! `--max-memory` and `--max-time`: how much a command may take, checked
//! against the core's estimate ([`mokey_core::cost`]) before the work starts.

use anyhow::Result;
use clap::Args;

use crate::input::InputError;

/// How much memory and time a command may take, checked against an
/// estimate before the work starts.
#[derive(Args, Debug, Clone, Copy)]
pub struct LimitArgs {
    /// The most memory the work may take: bytes, or with K, M, G or T
    /// (binary: 1G = 2³⁰ bytes). Default 2G.
    #[arg(long, value_parser = parse_bytes)]
    pub max_memory: Option<u64>,
    /// The most time the work may be expected to take, in seconds
    /// (an estimate from the take's size). Default 600.
    #[arg(long, allow_negative_numbers = true)]
    pub max_time: Option<f64>,
}

impl LimitArgs {
    pub fn limits(self) -> Result<mokey_core::cost::Limits> {
        let mut limits = mokey_core::cost::Limits::default();
        if let Some(b) = self.max_memory {
            limits.max_bytes = b;
        }
        if let Some(t) = self.max_time {
            if !(t.is_finite() && t > 0.0) {
                return Err(InputError(format!(
                    "--max-time: expected a number of seconds above 0, found {t}"
                ))
                .into());
            }
            limits.max_seconds = t;
        }
        Ok(limits)
    }
}

/// `2G`, `512M`, `1.5G`, `1000000`.
fn parse_bytes(text: &str) -> std::result::Result<u64, String> {
    let t = text.trim();
    let (number, scale) = match t.chars().last().map(|c| c.to_ascii_uppercase()) {
        Some('K') => (&t[..t.len() - 1], 1u64 << 10),
        Some('M') => (&t[..t.len() - 1], 1 << 20),
        Some('G') => (&t[..t.len() - 1], 1 << 30),
        Some('T') => (&t[..t.len() - 1], 1 << 40),
        _ => (t, 1),
    };
    match number.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v * (scale as f64) < u64::MAX as f64 => {
            Ok((v * scale as f64) as u64)
        }
        _ => Err(format!(
            "expected a size such as 2G, 512M or 1000000, found {text:?}"
        )),
    }
}
