#include "armeye/core/heap.hpp"

#include <sys/resource.h>

#include <cstring>
#include <memory>

#include <gtest/gtest.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace armeye {
namespace {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitizerAllocator = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kSanitizerAllocator = true;
#else
constexpr bool kSanitizerAllocator = false;
#endif
#else
constexpr bool kSanitizerAllocator = false;
#endif

long MinorFaults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

TEST(RetainHeapForReuse, ServesAnImageSizedBufferFromTheHeapAndReusesItsPagesWithoutFaults) {
#if !defined(__GLIBC__)
  GTEST_SKIP() << "not glibc";
#else
  if (kSanitizerAllocator) GTEST_SKIP() << "a sanitizer's allocator ignores mallopt";
  ASSERT_TRUE(RetainHeapForReuse());
  constexpr std::size_t kBytes = std::size_t{24} << 20;  // a cost volume; below the threshold
  const std::size_t mmapped_before = mallinfo2().hblks;
  {
    std::unique_ptr<char[]> first(new char[kBytes]);
    std::memset(first.get(), 1, kBytes);
    // glibc's default would have mmap()ed this block (its threshold starts at 128 KiB).
    EXPECT_EQ(mallinfo2().hblks, mmapped_before);
  }
  const long faults_before = MinorFaults();
  for (int cycle = 0; cycle < 3; ++cycle) {
    std::unique_ptr<char[]> again(new char[kBytes]);
    std::memset(again.get(), 2, kBytes);
    volatile char sink = again[kBytes - 1];
    (void)sink;
  }
  const long pages = static_cast<long>(kBytes / 4096);
  EXPECT_LT(MinorFaults() - faults_before, pages / 20) << "the freed pages were not reused";
#endif
}

}  // namespace
}  // namespace armeye
