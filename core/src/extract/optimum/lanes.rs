//! Markers in blocks of [`LANES`], one coordinate per array, so that a sum
//! over a frame's markers runs as [`LANES`] independent sums the compiler
//! puts side by side (f64x2 registers with SSE2 and with WebAssembly's
//! SIMD).

use glam::DVec3;

/// Markers per block, as measured best for the cubic error pass (the
/// app's default) on each target (`docs/benchmarks.md`, session 26): two
/// natively, one SSE2 register (four spilled the sums to the stack, 1.4×
/// slower); four in WebAssembly, where V8's code for blocks of two was
/// 1.35× slower. The lanes' sums therefore differ between the two in the
/// last bits; within each target they are the same run to run.
#[cfg(not(target_arch = "wasm32"))]
pub(super) const LANES: usize = 2;
#[cfg(target_arch = "wasm32")]
pub(super) const LANES: usize = 4;
pub(super) type Block = [f64; LANES];
/// Per lane, all ones where a sample is there, 0 where not: a mask on a
/// value's bits, which makes even a NaN beside a missing sample +0. (One
/// bit per lane, expanded in the loops, was up to 12 % slower.)
pub(super) type Mask = [u64; LANES];

/// `v` where `mask` is set, else +0.
#[inline]
pub(super) fn masked(v: f64, mask: u64) -> f64 {
    f64::from_bits(v.to_bits() & mask)
}

/// `a − b`, lane by lane.
#[inline]
pub(super) fn sub(a: &Block, b: &Block) -> Block {
    std::array::from_fn(|l| a[l] - b[l])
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

    /// Blocks `range`, as (x, y, z).
    pub(super) fn slices(&self, range: std::ops::Range<usize>) -> [&[Block]; 3] {
        [
            &self.x[range.clone()],
            &self.y[range.clone()],
            &self.z[range],
        ]
    }
}
