//! Warnings as `--json` writes them, and the measures' own warnings.

use mokey_core::{Location, Warning};
use serde::Serialize;
use serde_json::Value;

#[derive(Serialize)]
pub(crate) struct WarningJson<'a> {
    pub(crate) code: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) line: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(crate) byte: Option<u64>,
    pub(crate) message: &'a str,
}

pub(crate) fn warnings_json(warnings: &[Warning]) -> Value {
    let list: Vec<WarningJson<'_>> = warnings
        .iter()
        .map(|w| WarningJson {
            code: w.code.as_str(),
            line: match w.location {
                Some(Location::Line { line, .. }) => Some(line),
                _ => None,
            },
            byte: match w.location {
                Some(Location::Byte(b)) => Some(b),
                _ => None,
            },
            message: &w.message,
        })
        .collect();
    serde_json::to_value(list).unwrap_or(Value::Null)
}

/// What the measures cannot say: a take with nothing to measure, markers
/// the source never has.
pub(crate) fn measure_warnings(
    m: &mokey_core::measure::Measures,
    names: &[String],
) -> Vec<Warning> {
    let mut out = Vec::new();
    if !m.measured() {
        out.push(Warning::new(
            mokey_core::WarningCode::NoMeasuredSample,
            "no sample has a position in the source, so no error can be measured (mean_error_mm is null)",
        ));
        return out;
    }
    let unmeasured: Vec<&str> = names
        .iter()
        .zip(&m.per_marker_samples)
        .filter(|(_, n)| **n == 0)
        .map(|(name, _)| name.as_str())
        .collect();
    if !unmeasured.is_empty() {
        out.push(Warning::new(
            mokey_core::WarningCode::UnmeasuredMarker,
            format!(
                "{} markers have no sample to measure (their mean_error_mm is null): {}",
                unmeasured.len(),
                unmeasured.join(", ")
            ),
        ));
    }
    out
}
