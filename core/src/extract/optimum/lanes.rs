//! Markers in blocks of [`LANES`], one coordinate per array, so that a sum
//! over a frame's markers runs as [`LANES`] independent sums the compiler
//! puts side by side (one f64x2 register with SSE2 and with WebAssembly's
//! SIMD). Each lane adds in the same order on every platform, so the sums
//! are the same to the bit everywhere.

use glam::DVec3;

/// Markers per block.
pub(super) const LANES: usize = 2;
pub(super) type Block = [f64; LANES];
/// Per lane, all ones where a sample is there, 0 where not: a mask on a
/// value's bits, which makes even a NaN beside a missing sample +0. (One
/// bit per lane, expanded in the loops, was 10 % slower.)
pub(super) type Mask = [u64; LANES];

/// `v` where `mask` is set, else +0.
#[inline]
pub(super) fn masked(v: f64, mask: u64) -> f64 {
    f64::from_bits(v.to_bits() & mask)
}

/// Blocks of 3-vectors, x, y and z apart.
#[derive(Clone, Debug, Default)]
pub(super) struct Columns {
    pub(super) x: Vec<Block>,
    pub(super) y: Vec<Block>,
    pub(super) z: Vec<Block>,
}

impl Columns {
    pub(super) fn zeroed(len: usize) -> Self {
        let mut c = Self::default();
        c.reset(len);
        c
    }

    /// `len` blocks of zeros.
    pub(super) fn reset(&mut self, len: usize) {
        for v in [&mut self.x, &mut self.y, &mut self.z] {
            v.clear();
            v.resize(len, [0.0; LANES]);
        }
    }

    pub(super) fn set(&mut self, at: usize, v: DVec3) {
        let (k, l) = (at / LANES, at % LANES);
        self.x[k][l] = v.x;
        self.y[k][l] = v.y;
        self.z[k][l] = v.z;
    }

    pub(super) fn get(&self, at: usize) -> DVec3 {
        let (k, l) = (at / LANES, at % LANES);
        DVec3::new(self.x[k][l], self.y[k][l], self.z[k][l])
    }

    /// Blocks `range`, as (x, y, z).
    pub(super) fn slices(&self, range: std::ops::Range<usize>) -> [&[Block]; 3] {
        [
            &self.x[range.clone()],
            &self.y[range.clone()],
            &self.z[range],
        ]
    }
}
