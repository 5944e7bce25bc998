//! Bounds-checked reading of a C3D file's bytes in its processor's byte order
//! (Intel, DEC/VAX, MIPS), and the errors and warnings that name the byte.

use crate::diagnostics::{Location, ParseError, Warning, WarningCode};

/// How the file stores numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Processor {
    /// Little-endian IEEE (processor byte 84).
    Intel,
    /// Little-endian integers, VAX F-floats (85).
    Dec,
    /// Big-endian IEEE (86).
    Mips,
}

impl Processor {
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Intel => "Intel",
            Self::Dec => "DEC",
            Self::Mips => "MIPS",
        }
    }
}

pub(super) const BLOCK: usize = 512;

pub(super) fn err(at: usize, message: impl Into<String>) -> ParseError {
    ParseError {
        location: Location::Byte(at as u64),
        message: message.into(),
    }
}

pub(super) fn warning(code: WarningCode, at: Option<usize>, message: String) -> Warning {
    Warning {
        code,
        location: at.map(|b| Location::Byte(b as u64)),
        message,
    }
}

/// The file's bytes with reads checked and decoded for its processor.
pub(super) struct Bytes<'a> {
    pub(super) b: &'a [u8],
    pub(super) processor: Processor,
}

impl Bytes<'_> {
    pub(super) fn get<const N: usize>(&self, at: usize, what: &str) -> Result<[u8; N], ParseError> {
        at.checked_add(N)
            .and_then(|end| self.b.get(at..end))
            .and_then(|s| <[u8; N]>::try_from(s).ok())
            .ok_or_else(|| {
                err(
                    at,
                    format!(
                        "the file ends (at {} bytes) inside {what}, which needs {N} bytes here",
                        self.b.len()
                    ),
                )
            })
    }

    pub(super) fn u8(&self, at: usize, what: &str) -> Result<u8, ParseError> {
        Ok(self.get::<1>(at, what)?[0])
    }

    pub(super) fn i8(&self, at: usize, what: &str) -> Result<i8, ParseError> {
        Ok(i8::from_ne_bytes(self.get::<1>(at, what)?))
    }

    pub(super) fn i16(&self, at: usize, what: &str) -> Result<i16, ParseError> {
        let b = self.get::<2>(at, what)?;
        Ok(self.decode_i16(b))
    }

    pub(super) fn u16(&self, at: usize, what: &str) -> Result<u16, ParseError> {
        Ok(self.i16(at, what)?.cast_unsigned())
    }

    pub(super) fn f32(&self, at: usize, what: &str) -> Result<f32, ParseError> {
        let b = self.get::<4>(at, what)?;
        Ok(self.decode_f32(b))
    }

    #[inline]
    pub(super) fn decode_i16(&self, b: [u8; 2]) -> i16 {
        match self.processor {
            Processor::Intel | Processor::Dec => i16::from_le_bytes(b),
            Processor::Mips => i16::from_be_bytes(b),
        }
    }

    #[inline]
    pub(super) fn decode_f32(&self, b: [u8; 4]) -> f32 {
        match self.processor {
            Processor::Intel => f32::from_le_bytes(b),
            Processor::Mips => f32::from_be_bytes(b),
            Processor::Dec => dec_f32(b),
        }
    }
}

/// A VAX F-float: two little-endian 16-bit words, the first holding sign,
/// exponent and the fraction's top; exponent bias 128 with the hidden bit
/// at 0.1, so the IEEE number with the same bits (words swapped) is 4× it.
#[inline]
pub(super) fn dec_f32(b: [u8; 4]) -> f32 {
    let bits = u32::from_le_bytes([b[2], b[3], b[0], b[1]]);
    f32::from_bits(bits) / 4.0
}
