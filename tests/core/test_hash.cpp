// core/hash.h: FNV-1a 64 matches the published test vectors, and chained calls hash the concatenation.
#include <catch2/catch.hpp>

#include <string>

#include "core/hash.h"

TEST_CASE("fnv1a64: the published test vectors; chained calls equal one call on the concatenation", "[hash]") {
  using gradnav::fnv1a64;
  CHECK(fnv1a64("", 0) == 0xcbf29ce484222325ull);
  CHECK(fnv1a64("a", 1) == 0xaf63dc4c8601ec8cull);
  CHECK(fnv1a64("foobar", 6) == 0x85944171f73967e8ull);
  const std::string ab = "gradnav-splat";
  CHECK(fnv1a64(ab.data() + 7, ab.size() - 7, fnv1a64(ab.data(), 7)) == fnv1a64(ab.data(), ab.size()));
  CHECK(fnv1a64("b", 1) != fnv1a64("a", 1));
}
