//! How the event engine's arrays meet the memory system. Nothing here changes a number.
//!
//! The event loop visits particles in the order of their event times, not of memory: at
//! N = 10⁶ (about 1 GB of per-particle arrays, cell lists and queue) nearly every array
//! access of a popped particle misses the caches and, with 4 KiB pages, the TLB too (its
//! 1536 entries span 6 MiB). Two remedies, both hints to the hardware and the kernel:
//! - [`huge_pages`]: the arrays live on 2 MiB pages where the kernel offers them
//!   (Linux's transparent huge pages in their usual `madvise` mode), so that the TLB spans
//!   3 GiB and a miss costs one memory access instead of a page walk and one;
//! - [`prefetch`]: the loads an event will make are issued together ahead of use, so that
//!   their latencies overlap instead of adding up.
//!
//! Both are written here because no maintained crate offers them for a `Vec` (std's
//! prefetch intrinsic is unstable; `madvise` is a libc call).

/// Ask the CPU to start loading the cache line that holds `r` into all its caches.
#[inline(always)]
pub(crate) fn prefetch<T>(r: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is a hint to the cache: it never faults (not even on an invalid
    // address) and changes no value; the address here is a live reference anyway.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>((r as *const T).cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = r;
}

/// Arrays smaller than this stay on ordinary pages (a huge page would mostly be empty,
/// and small arrays stay in the caches anyway).
const HUGE_MIN_BYTES: usize = 1 << 20;

/// A copy of `src` whose pages the kernel is asked to back with huge pages: advised
/// (`MADV_HUGEPAGE`, for pages faulted in later) and collapsed at once (`MADV_COLLAPSE`,
/// Linux ≥ 6.1, for the pages already there: a fresh allocation is often memory that an
/// earlier array freed, already on small pages). Arrays under [`HUGE_MIN_BYTES`] and
/// systems without transparent huge pages get a plain copy.
pub(crate) fn huge_pages<T: Copy>(src: &[T]) -> Vec<T> {
    let mut v: Vec<T> = Vec::with_capacity(src.len());
    advise_huge(&v, false);
    v.extend_from_slice(src);
    advise_huge(&v, true);
    v
}

/// `madvise` over the whole 2 MiB-aligned pages inside `v`'s allocation: `MADV_HUGEPAGE`,
/// then (if `collapse`) `MADV_COLLAPSE`.
fn advise_huge<T>(v: &Vec<T>, collapse: bool) {
    let bytes = v.capacity() * std::mem::size_of::<T>();
    if bytes < HUGE_MIN_BYTES {
        return;
    }
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        // Linux's value on every architecture (libc names it for glibc targets only)
        const MADV_COLLAPSE: libc::c_int = 25;
        let start = v.as_ptr() as usize;
        let (lo, hi) = (start.div_ceil(HUGE) * HUGE, (start + bytes) / HUGE * HUGE);
        if hi > lo {
            let advice = if collapse {
                MADV_COLLAPSE
            } else {
                libc::MADV_HUGEPAGE
            };
            // SAFETY: the range lies inside this Vec's own allocation; both advices only
            // change how the kernel backs it (a collapse copies the contents to huge
            // pages), never the contents. A kernel without them refuses (EINVAL), which
            // changes nothing.
            unsafe {
                libc::madvise(lo as *mut libc::c_void, hi - lo, advice);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = collapse;
}

/// `a[k] ← a[perm[k] − offset]` for every `k`, in place (no new allocation, so the array
/// keeps its pages), by following the cycles of the permutation; `seen` is scratch of at
/// least `a.len()`.
pub(crate) fn permute<T: Copy>(a: &mut [T], perm: &[usize], offset: usize, seen: &mut [bool]) {
    let seen = &mut seen[..a.len()];
    seen.fill(false);
    for s in 0..a.len() {
        if seen[s] {
            continue;
        }
        let first = a[s];
        let mut k = s;
        loop {
            seen[k] = true;
            let src = perm[k] - offset;
            if src == s {
                a[k] = first;
                break;
            }
            a[k] = a[src];
            k = src;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_in_place_equals_a_gather() {
        // random permutations (xorshift Fisher–Yates), with an offset as for the rods
        let mut s: u64 = 0x2545_f491_4f6c_dd1d;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        for n in [1usize, 2, 7, 100, 1000] {
            let off = 5;
            let mut perm: Vec<usize> = (off..off + n).collect();
            for k in (1..n).rev() {
                perm.swap(k, (next() % (k as u64 + 1)) as usize);
            }
            let a: Vec<u64> = (0..n).map(|_| next()).collect();
            let gather: Vec<u64> = perm.iter().map(|&p| a[p - off]).collect();
            let mut b = huge_pages(&a);
            assert_eq!(b, a);
            permute(&mut b, &perm, off, &mut vec![false; n + 3]);
            assert_eq!(b, gather, "n = {n}");
        }
    }
}
