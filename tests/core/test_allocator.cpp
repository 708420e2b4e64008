// core/allocator.h: after retain_freed_memory() (the test runner's main calls it, as every program's does), a
// large block that is freed stays in the process for the next allocation instead of going back to the kernel.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <cstring>

#include "core/allocator.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

// Under AddressSanitizer malloc is the sanitizer's own allocator, which mallopt does not steer.
#if defined(__SANITIZE_ADDRESS__)
#define GRADNAV_OWN_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define GRADNAV_OWN_MALLOC 0
#endif
#endif
#ifndef GRADNAV_OWN_MALLOC
#define GRADNAV_OWN_MALLOC 1
#endif

TEST_CASE("a freed 16 MiB block stays in the heap for the next allocation", "[allocator]") {
#if !defined(__GLIBC__) || !GRADNAV_OWN_MALLOC
  WARN("GRADNAV_SKIPPED: not glibc's malloc (another C library or a sanitizer's allocator): nothing to check");
#else
  gradnav::retain_freed_memory();
  constexpr std::size_t kBytes = 16u << 20;
  const std::size_t mapped_before = mallinfo2().hblkhd;  // bytes in blocks that have their own mmap
  char* block = static_cast<char*>(std::malloc(kBytes));
  REQUIRE(block != nullptr);
  std::memset(block, 1, kBytes);
  CHECK(mallinfo2().hblkhd == mapped_before);  // served from the heap, not by a fresh mmap
  std::free(block);
  CHECK(mallinfo2().fordblks >= kBytes);  // kept as free heap memory, not trimmed away
#endif
}
