//! Large surface buffers allocated for transparent huge pages.
//!
//! A buffer the kernel maps page by page costs one page fault per 4 KiB on its first write:
//! 16,384 for a 4096^2 surface, more time than the CPU path takes to evaluate it on the
//! 2-core VM of BENCHMARKS.md. Buffers of [`HUGE_PAGE_MIN_BYTES`] or more are therefore
//! advised for transparent huge pages (`madvise(MADV_HUGEPAGE)`, as numpy does for its
//! large arrays) before anything touches them, so that their first writes fault in 2 MiB
//! pages. Their contents are what `vec![0; n]` gives; where the kernel has no huge pages
//! (another OS, THP off) or `FORMCAGE_HUGE_PAGES=0` is set, they are plain `Vec`s.

/// Buffers of at least this many bytes are advised (numpy's threshold).
pub const HUGE_PAGE_MIN_BYTES: usize = 4 << 20;

/// `n` zeroed f32s (see the module docs).
pub fn zeroed_f32(n: usize) -> Vec<f32> {
    // `vec![0.0; n]` is calloc: a large one is fresh zero pages nothing has touched yet.
    let v = vec![0f32; n];
    advise(v.as_ptr().cast(), n * std::mem::size_of::<f32>());
    v
}

/// Whether buffers are advised at all: not with `FORMCAGE_HUGE_PAGES=0`.
fn allowed() -> bool {
    static ALLOWED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ALLOWED.get_or_init(|| std::env::var("FORMCAGE_HUGE_PAGES").map_or(true, |v| v != "0"))
}

#[cfg(target_os = "linux")]
fn advise(ptr: *const u8, bytes: usize) {
    if bytes < HUGE_PAGE_MIN_BYTES || !allowed() {
        return;
    }
    // The whole pages inside the buffer (madvise takes page-aligned ranges; the first and
    // last partial pages keep 4 KiB pages).
    const PAGE: usize = 4096;
    let start = (ptr as usize).next_multiple_of(PAGE);
    let end = (ptr as usize + bytes) / PAGE * PAGE;
    if end > start {
        // SAFETY: [start, end) lies inside the caller's live allocation; MADV_HUGEPAGE
        // changes how its pages are backed, never their contents. A refusal (a kernel
        // without THP) is harmless and ignored.
        unsafe {
            libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise(_ptr: *const u8, _bytes: usize) {
    let _ = allowed;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_are_zero_with_or_without_huge_pages() {
        // Above the threshold (advised on Linux) and below it.
        for n in [HUGE_PAGE_MIN_BYTES + 4099, 1000] {
            let v = zeroed_f32(n / 4);
            assert_eq!(v.len(), n / 4);
            assert!(v.iter().all(|&x| x.to_bits() == 0));
        }
    }
}
