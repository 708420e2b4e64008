// The LLVMFuzzerInitialize of every target that needs no other set-up: quiet standard streams (fuzz_common.h).
// Linked into those targets by fuzz/CMakeLists.txt; fuzz_checkpoint defines its own.
#include "fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  gradnav::fuzz::silence_std_streams();
  return 0;
}
