//! Large buffers backed by the kernel's huge pages where it offers them.
//!
//! A log's vectors are written once, front to back, right after they are allocated; on
//! Linux every 4 KiB page of them then costs a page fault on its first write, which on a
//! virtual machine is several microseconds: a 200,000-sample log's 13 MB is 3,200 faults,
//! a sixth of its reading time. Advised with `madvise(MADV_HUGEPAGE)` (which
//! transparent huge pages honour in their default `madvise` mode), the same memory faults
//! in 2 MiB pages, 7 times instead. Only a hint: where the kernel or the platform does not
//! take it, nothing changes but the speed.

/// The smallest allocation worth advising, bytes (a huge page is 2 MiB; below two of them
/// the whole pages inside are too few to matter).
const MIN_ADVISED: usize = 4 << 20;

/// The huge page size advised for, bytes (x86-64's and aarch64's transparent huge page).
const HUGE_PAGE: usize = 2 << 20;

/// Advise the kernel to back the whole huge pages inside `v`'s allocation (its capacity)
/// with huge pages, before they are first written; allocations under [`MIN_ADVISED`], and
/// every platform but Linux, are left as they are.
pub(super) fn prefer_huge_pages<T>(v: &mut Vec<T>) {
    let bytes = v.capacity().saturating_mul(std::mem::size_of::<T>());
    if bytes < MIN_ADVISED {
        return;
    }
    let start = v.as_mut_ptr() as usize;
    // whole huge pages inside [start, start + bytes)
    let first = start.div_ceil(HUGE_PAGE) * HUGE_PAGE;
    let end = (start + bytes) / HUGE_PAGE * HUGE_PAGE;
    if end > first {
        advise(first, end - first);
    }
}

#[cfg(target_os = "linux")]
fn advise(addr: usize, len: usize) {
    // SAFETY: [addr, addr + len) lies inside one live allocation this process owns (a
    // vector's capacity, rounded inward to page boundaries), and MADV_HUGEPAGE changes how
    // its pages are backed, never their contents or who may use them. The result is
    // ignored: EINVAL (no transparent huge pages in this kernel) leaves the default.
    unsafe {
        libc::madvise(addr as *mut libc::c_void, len, libc::MADV_HUGEPAGE);
    }
}

#[cfg(not(target_os = "linux"))]
fn advise(_addr: usize, _len: usize) {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn advised_vectors_keep_their_contents_and_capacity() {
        // small, large, and empty-but-reserved vectors: the hint may not change a value
        for n in [0usize, 10, 1 << 20, 3 << 20] {
            let mut v: Vec<u64> = Vec::with_capacity(n);
            prefer_huge_pages(&mut v);
            v.extend((0..n as u64).map(|k| k * 3 + 1));
            let cap = v.capacity();
            prefer_huge_pages(&mut v);
            assert_eq!(v.capacity(), cap);
            assert!(v.iter().enumerate().all(|(k, &x)| x == k as u64 * 3 + 1));
        }
    }
}
