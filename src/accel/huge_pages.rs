//! A fixed-size array on transparent huge pages, for the tree data every ray walks.
//!
//! Why: an incoherent ray touches a few nodes and leaf blocks scattered over tens of megabytes
//! (the 1 M-triangle knot: 12 MB of wide nodes, 55 MB of leaf blocks). With 4 KiB pages nearly
//! every such touch also misses the TLB; 2 MiB pages cover the whole tree with a few dozen TLB
//! entries. Embree does the same: its allocator `madvise`s its BVH memory `MADV_HUGEPAGE`
//! (measured: Intel Embree 3.13's process holds its 64 MB BVH in anonymous huge pages on this
//! machine, whose THP policy is `madvise`). Measured on the knot (BENCHMARKS.md, issue 7):
//! incoherent rays +15–22 % (1 and 2 threads), primary and shadow rays within the noise; the
//! price is the first touch of the huge pages, 0–90 ms of a 500–600 ms build at 2 threads here
//! (a VM, where fresh 2 MiB pages fault slowly).
//!
//! On Linux the buffer is 2 MiB-aligned and advised before its first touch, so the kernel can
//! back it with huge pages when the page fault comes; elsewhere (or if the kernel declines) it is
//! an ordinary allocation, with the same contents.

use rayon::prelude::*;
use std::alloc::{alloc, dealloc, handle_alloc_error, Layout};
use std::mem::MaybeUninit;
use std::ops::Deref;
use std::ptr::NonNull;

/// Size and alignment of a huge page (x86-64 and aarch64 with 4 KiB base pages).
const HUGE_PAGE: usize = 2 << 20;

/// An immutable array of `T`, allocated huge-page aligned and advised for transparent huge pages
/// when it spans at least one huge page.
pub struct HugePageArray<T: Copy + Send + Sync> {
    ptr: NonNull<T>,
    len: usize,
    layout: Option<Layout>,
}

// SAFETY: the array owns its elements (like `Box<[T]>`) and is never mutated after construction.
unsafe impl<T: Copy + Send + Sync> Send for HugePageArray<T> {}
// SAFETY: shared access is read-only.
unsafe impl<T: Copy + Send + Sync> Sync for HugePageArray<T> {}

impl<T: Copy + Send + Sync> HugePageArray<T> {
    /// Copies `items` into a new array.
    pub fn from_slice(items: &[T]) -> Self {
        Self::from_fn(items.len(), |i| items[i])
    }

    /// The array `[make(0), make(1), …, make(len − 1)]`, its elements made in parallel (rayon's
    /// current pool), each written once into its final place.
    pub fn from_fn(len: usize, make: impl Fn(usize) -> T + Send + Sync) -> Self {
        let bytes = len.checked_mul(size_of::<T>()).expect("array size overflows");
        if bytes < HUGE_PAGE {
            // Too small to gain anything: an ordinary allocation, leaked into a raw pointer.
            let boxed: Box<[T]> = (0..len).into_par_iter().map(make).collect::<Vec<T>>().into_boxed_slice();
            let ptr = NonNull::new(Box::into_raw(boxed) as *mut T).expect("Box pointers are non-null");
            return HugePageArray { ptr, len, layout: None };
        }
        let layout = Layout::from_size_align(bytes.next_multiple_of(HUGE_PAGE), HUGE_PAGE.max(align_of::<T>()))
            .expect("array size overflows");
        // SAFETY: `layout` has a non-zero size.
        let raw = unsafe { alloc(layout) };
        let Some(ptr) = NonNull::new(raw as *mut T) else { handle_alloc_error(layout) };
        advise_huge_pages(raw, layout.size());
        // SAFETY: the block holds at least `len` `T`s and is aligned for `T`; it is viewed as
        // uninitialised until the loop below has written every element.
        let dst = unsafe { std::slice::from_raw_parts_mut(ptr.as_ptr() as *mut MaybeUninit<T>, len) };
        // One huge page per task: the first touch of a page (a fault that zeroes 2 MiB; measured
        // 3 ms per page on this VM the first time a process takes huge pages) is most of the
        // cost, and the threads take those faults side by side.
        let per_page = (HUGE_PAGE / size_of::<T>()).max(1);
        dst.par_chunks_mut(per_page).enumerate().for_each(|(c, chunk)| {
            for (k, d) in chunk.iter_mut().enumerate() {
                d.write(make(c * per_page + k));
            }
        });
        HugePageArray { ptr, len, layout: Some(layout) }
    }
}

#[cfg(target_os = "linux")]
fn advise_huge_pages(ptr: *mut u8, bytes: usize) {
    // SAFETY: `ptr..ptr + bytes` is one allocation of ours; madvise only changes the kernel's
    // paging policy for it (an error, e.g. THP disabled, leaves ordinary pages).
    unsafe { libc::madvise(ptr as *mut libc::c_void, bytes, libc::MADV_HUGEPAGE) };
}

#[cfg(not(target_os = "linux"))]
fn advise_huge_pages(_ptr: *mut u8, _bytes: usize) {}

impl<T: Copy + Send + Sync> Deref for HugePageArray<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        // SAFETY: `ptr` points to `len` initialised `T`s owned by `self`.
        unsafe { std::slice::from_raw_parts(self.ptr.as_ptr(), self.len) }
    }
}

impl<T: Copy + Send + Sync> Drop for HugePageArray<T> {
    fn drop(&mut self) {
        match self.layout {
            // SAFETY: allocated in `from_slice` with this layout.
            Some(layout) => unsafe { dealloc(self.ptr.as_ptr() as *mut u8, layout) },
            // SAFETY: made by `Box::into_raw` of a `Box<[T]>` of `len` elements.
            None => unsafe {
                drop(Box::from_raw(std::ptr::slice_from_raw_parts_mut(self.ptr.as_ptr(), self.len)));
            },
        }
    }
}

impl<T: Copy + Send + Sync> Default for HugePageArray<T> {
    fn default() -> Self {
        Self::from_slice(&[])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contents_survive_in_both_kinds_of_allocation() {
        for n in [0usize, 1, 1000, (HUGE_PAGE / 8) + 3] {
            let v: Vec<u64> = (0..n as u64).map(|i| i.wrapping_mul(0x9e37_79b9_7f4a_7c15)).collect();
            let a = HugePageArray::from_slice(&v);
            assert_eq!(&a[..], &v[..]);
            if n * 8 >= HUGE_PAGE {
                assert_eq!(a.as_ptr() as usize % HUGE_PAGE, 0, "huge-page aligned");
            }
        }
    }
}
