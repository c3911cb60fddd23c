#include "armeye/core/heap.hpp"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace armeye {

bool RetainHeapForReuse() {
#if defined(__GLIBC__)
  // mallopt returns 1 on success, 0 when the value is out of range or the allocator is not
  // glibc's own (ASan and TSan intercept it and refuse).
  const bool threshold =
      mallopt(M_MMAP_THRESHOLD, static_cast<int>(kRetainedAllocationMaxBytes)) == 1;
  const bool trim = mallopt(M_TRIM_THRESHOLD, 1 << 30) == 1;
  return threshold && trim;
#else
  return false;
#endif
}

}  // namespace armeye
