// How the process's heap treats freed memory. Call retain_freed_memory() once at the start of main(), before any
// thread starts; every program of the project does (gradnav, the benchmarks, the test runner).
//
// Why: glibc's malloc serves large blocks with mmap and gives them back to the kernel on free (and trims the top
// of the heap past 128 KiB), so a loop that allocates and frees the same large tensors pays a fresh set of
// zero-filled pages every iteration. LibTorch's convolutions do exactly that: the frozen visual encoder on a
// batch of 32 images took 12-20 ms instead of 3 ms, depending on the allocation history of the process, with
// half of the time in the kernel. Keeping freed memory in the process (up to 1 GiB above what is in use) makes
// that time the arithmetic's and removes the run-to-run spread. It changes no result, only where memory comes
// from. No-op where the C library is not glibc.
#pragma once

namespace gradnav {

void retain_freed_memory();

}  // namespace gradnav
