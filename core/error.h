// gradnav's one exception type. Messages name the file, key or value at fault, so a user can fix the input
// without reading the source: "scene.yaml: key 'start': expected 3 numbers, got 2".
#pragma once

#include <stdexcept>
#include <string>

namespace gradnav {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace gradnav
