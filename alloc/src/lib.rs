//! The allocator of Mokey's native binaries (`mokey`, the benchmark
//! programs): the system allocator, unchanged, except that on Linux a block
//! of 4 MiB or more is advised onto transparent huge pages
//! (`madvise(MADV_HUGEPAGE)`) before anything touches it.
//!
//! Why: a long take's positions are one large block (59 MB for a 75 MB TRC),
//! and with 4 KiB pages the kernel takes one fault per page to hand it over,
//! about 15 000 faults. With the advice, `mokey info --threads 1` on a 75 MB
//! TRC takes 7–13 ms less (of 140–165).
//! Debian and Ubuntu ship transparent huge pages in `madvise` mode, so a
//! program must ask for them; glibc asks only when the user sets
//! `GLIBC_TUNABLES=glibc.malloc.hugetlb=1`, which is what this does from
//! inside. Where the kernel has them off (`never`) the advice is ignored;
//! elsewhere than Linux this is the system allocator.
//!
//! Blocks are neither moved nor padded. The advice covers the pages the
//! block touches; a page at its edge that it shares with a neighbour (only
//! for blocks from glibc's heap rather than a mapping of their own) is then
//! advised too, which is a hint and changes none of its bytes.
//!
//! ```
//! #[global_allocator]
//! static ALLOCATOR: mokey_alloc::HugePages = mokey_alloc::HugePages;
//!
//! fn main() {
//!     let positions = vec![0.0f64; 8 << 20];
//!     assert_eq!(positions.len(), 8 << 20);
//! }
//! ```

// The one crate of the workspace with unsafe code: implementing
// `GlobalAlloc` is unsafe by definition, and so is calling madvise.
#![expect(
    unsafe_code,
    reason = "GlobalAlloc and madvise are unsafe by definition"
)]

use std::alloc::{GlobalAlloc, Layout, System};

/// The system allocator, with blocks of [`ADVISED_FROM`] bytes or more
/// advised onto huge pages (see the crate's documentation).
#[derive(Debug, Clone, Copy, Default)]
pub struct HugePages;

/// The smallest block advised onto huge pages.
pub const ADVISED_FROM: usize = 4 << 20;

/// The base page of x86-64 (and of most aarch64 kernels). A smaller real
/// page only makes the advised range a few pages short of the block's edges.
#[cfg(any(target_os = "linux", test))]
const PAGE: usize = 4 << 10;

// SAFETY: every method forwards its arguments unchanged to `System`, whose
// contract is the one `GlobalAlloc` asks for, and returns what `System`
// returned; `advise` only gives the kernel a hint about pages inside the
// block just returned, which changes neither their contents nor who owns them.
unsafe impl GlobalAlloc for HugePages {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller keeps `GlobalAlloc::alloc`'s contract, which is
        // `System.alloc`'s.
        let block = unsafe { System.alloc(layout) };
        advise(block, layout.size());
        block
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as for `alloc`.
        let block = unsafe { System.alloc_zeroed(layout) };
        advise(block, layout.size());
        block
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System` through this allocator with
        // `layout`, as the caller guarantees.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: as for `dealloc`, and the caller keeps `realloc`'s contract
        // on `new_size`.
        let block = unsafe { System.realloc(ptr, layout, new_size) };
        advise(block, new_size);
        block
    }
}

/// The pages (4 KiB) that `[block, block + size)` touches, when it is large:
/// the range to advise. It is the whole mapping when glibc mapped the block
/// by itself (as it does for large ones), so the mapping is not split, and
/// glibc can still grow it in place with `mremap` (which works on one
/// mapping only; after a split it copied instead). The kernel puts huge
/// pages on the 2 MiB-aligned stretches of an advised range.
#[cfg(any(target_os = "linux", test))]
fn pages_of(block: usize, size: usize) -> Option<(usize, usize)> {
    if size < ADVISED_FROM || block == 0 {
        return None;
    }
    let start = block / PAGE * PAGE;
    let end = block.checked_add(size)?.checked_next_multiple_of(PAGE)?;
    Some((start, end - start))
}

#[cfg(target_os = "linux")]
fn advise(block: *mut u8, size: usize) {
    if let Some((start, len)) = pages_of(block as usize, size) {
        // SAFETY: `[start, start + len)` is the pages the block the allocator
        // just returned lies in, page-aligned as madvise needs, all mapped.
        // MADV_HUGEPAGE is a hint: it changes no byte of the block and unmaps
        // nothing, and a failure (huge pages off, an old kernel) leaves the
        // block as it was, so the result is ignored.
        unsafe {
            libc::madvise(start as *mut libc::c_void, len, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise(_block: *mut u8, _size: usize) {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pages_a_large_block_touches_are_advised() {
        let mib = 1 << 20;
        assert_eq!(pages_of(0x1000_0010, 3 * mib), None, "small");
        assert_eq!(pages_of(0, 64 * mib), None, "null");
        // An mmap'd glibc block: 16 bytes into its mapping.
        let block = 0x7f00_0000_1010;
        let (start, len) = pages_of(block, 59 * mib).expect("large");
        assert_eq!(start, 0x7f00_0000_1000);
        assert_eq!((start + len) % PAGE, 0);
        assert!(start + len >= block + 59 * mib);
        assert!(start + len - (block + 59 * mib) < PAGE);
        assert_eq!(pages_of(usize::MAX - mib, 8 * mib), None, "wraps");
    }

    #[test]
    fn a_large_vector_through_the_allocator_keeps_its_values() {
        static A: HugePages = HugePages;
        let layout = Layout::array::<u64>(1 << 20).expect("8 MiB layout");
        // SAFETY: a non-zero layout; the block is written only inside
        // itself and freed once with the same layout.
        unsafe {
            let p = A.alloc_zeroed(layout).cast::<u64>();
            assert!(!p.is_null());
            let values = std::slice::from_raw_parts_mut(p, 1 << 20);
            assert!(values.iter().all(|&v| v == 0));
            for (i, v) in values.iter_mut().enumerate() {
                *v = i as u64;
            }
            #[cfg(target_os = "linux")]
            assert_advised(p as usize);
            let q = A.realloc(p.cast(), layout, 16 << 20).cast::<u64>();
            let values = std::slice::from_raw_parts(q, 1 << 20);
            assert!(values.iter().enumerate().all(|(i, &v)| v == i as u64));
            A.dealloc(q.cast(), Layout::array::<u64>(2 << 20).expect("16 MiB"));
        }
    }

    /// The kernel's flags for the mapping holding `address` carry `hg`
    /// (MADV_HUGEPAGE), where the kernel has transparent huge pages at all.
    #[cfg(target_os = "linux")]
    fn assert_advised(address: usize) {
        if !std::path::Path::new("/sys/kernel/mm/transparent_hugepage").exists() {
            return;
        }
        let smaps = std::fs::read_to_string("/proc/self/smaps").expect("smaps");
        let mut inside = false;
        for line in smaps.lines() {
            if let Some((range, _)) = line.split_once(' ')
                && let Some((a, b)) = range.split_once('-')
                && let (Ok(a), Ok(b)) = (usize::from_str_radix(a, 16), usize::from_str_radix(b, 16))
            {
                inside = (a..b).contains(&address);
            } else if inside && let Some(flags) = line.strip_prefix("VmFlags:") {
                assert!(
                    flags.split_whitespace().any(|f| f == "hg"),
                    "the block's mapping is not advised: {flags}"
                );
                return;
            }
        }
        panic!("no mapping holds {address:#x}");
    }
}
