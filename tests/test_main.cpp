// The one Catch2 main of the test executables, with the heap set up as in every program of the project.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include "core/allocator.h"

int main(int argc, char** argv) {
  gradnav::retain_freed_memory();
  return Catch::Session().run(argc, argv);
}
