//! The parameter section: groups and parameters as the file lists them, and
//! the typed lookups the reader asks of them (numbers, counts, strings).

use std::collections::HashMap;

use super::bytes::{Bytes, err, warning};
use crate::diagnostics::{ParseError, Warning, WarningCode};

/// A parameter: its type, dimensions and where its data lies.
#[derive(Clone, Debug)]
pub(super) struct Param {
    pub(super) kind: i8,
    pub(super) dims: Vec<usize>,
    pub(super) data: usize,
    /// Byte offset of the parameter's record, for messages.
    pub(super) at: usize,
}

impl Param {
    pub(super) fn elem_size(&self) -> usize {
        usize::from(self.kind.unsigned_abs())
    }

    /// Elements: 1 for a scalar (no dimensions), else their product
    /// (saturating: a lying product fails the bounds check that follows).
    pub(super) fn count(&self) -> usize {
        self.dims.iter().fold(1usize, |a, &d| a.saturating_mul(d))
    }
}

/// The parameter section, by `GROUP:NAME` in upper case.
pub(super) struct Params {
    pub(super) map: HashMap<String, Param>,
}

impl Params {
    pub(super) fn get(&self, group: &str, name: &str) -> Option<&Param> {
        self.map.get(&format!("{group}:{name}"))
    }

    /// The parameter's values as numbers, whatever their stored type.
    pub(super) fn numbers(&self, f: &Bytes<'_>, group: &str, name: &str) -> Option<Vec<f64>> {
        let p = self.get(group, name)?;
        (0..p.count())
            .map(|k| {
                let at = p.data + k * p.elem_size();
                match p.kind {
                    1 => f.u8(at, "a parameter").ok().map(f64::from),
                    2 => f.i16(at, "a parameter").ok().map(f64::from),
                    4 => f.f32(at, "a parameter").ok().map(f64::from),
                    _ => None,
                }
            })
            .collect()
    }

    pub(super) fn number(&self, f: &Bytes<'_>, group: &str, name: &str) -> Option<f64> {
        self.numbers(f, group, name)?.first().copied()
    }

    /// A 16-bit count that writers store as signed: read as unsigned.
    pub(super) fn count16(&self, f: &Bytes<'_>, group: &str, name: &str) -> Option<u64> {
        let p = self.get(group, name)?;
        match p.kind {
            2 => f.u16(p.data, "a parameter").ok().map(u64::from),
            _ => self
                .number(f, group, name)
                .filter(|v| v.is_finite() && *v >= 0.0)
                .map(|v| {
                    #[expect(
                        clippy::cast_possible_truncation,
                        clippy::cast_sign_loss,
                        reason = "checked finite and not negative; saturates"
                    )]
                    let n = v as u64;
                    n
                }),
        }
    }

    /// A character parameter as strings: dims `[len, n]` give n strings.
    pub(super) fn strings(&self, f: &Bytes<'_>, group: &str, name: &str) -> Option<Vec<String>> {
        let p = self.get(group, name)?;
        if p.kind != -1 {
            return None;
        }
        let (len, n) = match p.dims[..] {
            [] => (1, 1),
            [len] => (len, 1),
            [len, n, ..] => (len, n),
        };
        (0..n)
            .map(|k| {
                let at = p.data + k * len;
                let raw = f.b.get(at..at.checked_add(len)?)?;
                let text: String = match std::str::from_utf8(raw) {
                    Ok(s) => s.to_owned(),
                    Err(_) => raw.iter().map(|&c| char::from(c)).collect(),
                };
                Some(text.trim_end_matches(['\0', ' ']).trim_start().to_owned())
            })
            .collect()
    }
}

pub(super) fn read_params(
    f: &Bytes<'_>,
    start: usize,
    warnings: &mut Vec<Warning>,
) -> Result<Params, ParseError> {
    let mut groups: HashMap<u8, String> = HashMap::new();
    let mut raw: Vec<(u8, String, Param)> = Vec::new();
    let mut at = start + 4;
    loop {
        // A zero name length, the file's end, or a zero offset ends it.
        let Ok(name_len) = f.i8(at, "a parameter record") else {
            warnings.push(warning(
                WarningCode::HeaderValue,
                Some(at),
                "the parameter section runs to the end of the file without its terminator; the parameters read so far are used".to_owned(),
            ));
            break;
        };
        if name_len == 0 {
            break;
        }
        let id = f.i8(at + 1, "a parameter record")?;
        let name_len = usize::from(name_len.unsigned_abs());
        let name_bytes =
            f.b.get(at + 2..at + 2 + name_len)
                .ok_or_else(|| err(at + 2, "the file ends inside a parameter name"))?;
        let name: String = name_bytes
            .iter()
            .map(|&c| char::from(c).to_ascii_uppercase())
            .collect();
        let next_at = at + 2 + name_len;
        let offset = f.i16(next_at, "a parameter record's offset")?;
        if id < 0 {
            groups.insert(id.unsigned_abs(), name);
        } else if id > 0 {
            let kind = f.i8(next_at + 2, "a parameter's type")?;
            if !matches!(kind, -1 | 1 | 2 | 4) {
                return Err(err(
                    next_at + 2,
                    format!(
                        "parameter {name}: expected a data type of -1 (char), 1 (byte), 2 (integer) or 4 (float), found {kind}"
                    ),
                ));
            }
            let ndims = usize::from(f.u8(next_at + 3, "a parameter's dimensions")?);
            let dims_at = next_at + 4;
            let dims: Vec<usize> =
                f.b.get(dims_at..dims_at + ndims)
                    .ok_or_else(|| {
                        err(
                            dims_at,
                            format!("parameter {name}: the file ends inside its dimensions"),
                        )
                    })?
                    .iter()
                    .map(|&d| usize::from(d))
                    .collect();
            let param = Param {
                kind,
                dims,
                data: dims_at + ndims,
                at,
            };
            let size = param.count().saturating_mul(param.elem_size());
            if param.data.saturating_add(size) > f.b.len() {
                return Err(err(
                    param.data,
                    format!(
                        "parameter {name}: its {size} bytes of data run past the end of the file"
                    ),
                ));
            }
            raw.push((id.unsigned_abs(), name, param));
        }
        if offset <= 0 {
            // 0 marks the last record; a negative offset would loop.
            if offset < 0 {
                warnings.push(warning(
                    WarningCode::HeaderValue,
                    Some(next_at),
                    format!("a parameter record points backwards (offset {offset}); the parameters read so far are used"),
                ));
            }
            break;
        }
        at = next_at + usize::from(offset.cast_unsigned());
    }
    let mut map = HashMap::new();
    for (id, name, param) in raw {
        let group = groups
            .get(&id)
            .cloned()
            .unwrap_or_else(|| format!("GROUP{id}"));
        map.insert(format!("{group}:{name}"), param);
    }
    Ok(Params { map })
}
