// FNV-1a, 64 bit: a fast, stable (across runs and builds) fingerprint of bytes, for telling data apart - not a
// cryptographic hash. Chain calls by passing the previous result as `h` to hash several buffers as one.
#pragma once

#include <cstddef>
#include <cstdint>

namespace gradnav {

constexpr std::uint64_t kFnv1aOffset = 14695981039346656037ull;  // 0xcbf29ce484222325

inline std::uint64_t fnv1a64(const void* data, std::size_t size, std::uint64_t h = kFnv1aOffset) {
  const auto* b = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) h = (h ^ b[i]) * 1099511628211ull;
  return h;
}

}  // namespace gradnav
