// Include this instead of <catch2/catch.hpp> in sim tests: LibTorch's logging (glog) defines CHECK, which would
// silently replace Catch's CHECK (an always-passing test), so LibTorch comes first and its CHECK is dropped.
#pragma once

#include <ATen/ATen.h>
#include <torch/csrc/autograd/autograd.h>
#undef CHECK
#include <catch2/catch.hpp>
