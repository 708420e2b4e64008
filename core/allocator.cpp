#include "core/allocator.h"

#include <cstdlib>  // defines __GLIBC__ on glibc

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace gradnav {

void retain_freed_memory() {
#if defined(__GLIBC__)
  // Blocks up to 32 MiB (glibc's maximum for this setting on 64-bit) come from the heap, not from mmap, and the
  // heap keeps up to 1 GiB of freed memory at its top instead of returning it at every free.
  mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 1024 * 1024 * 1024);
#endif
}

}  // namespace gradnav
