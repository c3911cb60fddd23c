// Process set-up: keep freed heap memory for reuse (the usual real-time Linux practice).
//
// glibc serves large allocations (above a dynamic threshold that starts at 128 KiB) with fresh
// mmap() pages and returns freed memory at the heap top to the kernel. Every image, cost volume
// and cloud of a reconstruction is such an allocation, so each scan re-faults its whole working
// set: on this project's 2-core VM that is more CPU than the arithmetic of several stages
// (docs/depth.md, "Allocator"). RetainHeapForReuse() raises the mmap threshold to glibc's maximum
// and stops trimming, so a long-running process reuses its pages; the price is that the resident
// size stays at its peak. Called first thing by armeyed, the armeye CLI and armeye_bench.
#pragma once

#include <cstddef>

namespace armeye {

/// Allocations below this many bytes come from the reusable heap after RetainHeapForReuse()
/// (glibc's largest allowed M_MMAP_THRESHOLD on 64-bit: 4 MiB * sizeof(long)).
inline constexpr std::size_t kRetainedAllocationMaxBytes = std::size_t{32} << 20;

/// Sets M_MMAP_THRESHOLD to kRetainedAllocationMaxBytes and M_TRIM_THRESHOLD to 1 GiB. Returns
/// false (and changes nothing it could not) when the allocator refuses, e.g. under a sanitizer's
/// allocator or a C library other than glibc. Call once, before threads start allocating.
bool RetainHeapForReuse();

}  // namespace armeye
