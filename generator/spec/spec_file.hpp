// Reading a spec file: only a regular file, at most kMaxSpecBytes, every
// failure a SpecError that says why (the system's reason for a file that
// cannot be opened).
#pragma once

#include "spec/model.hpp"

#include <cstddef>
#include <string>

namespace ctrlgen {

// A spec is a hand-written text; 4 MiB is a thousand times the largest in
// specs/. The bound keeps /dev/zero or a log file given by mistake from
// being read without end.
inline constexpr std::size_t kMaxSpecBytes = std::size_t{4} << 20;

// The bytes of the spec file at `path`.
std::string read_spec_text(const std::string& path);

// Where the spec at `path` names its model (the line of its `name` key), or
// the file alone when that cannot be read. Reads the TOML only: no GiNaC
// symbol is made, so calling it does not change what a later compile prints.
Location model_name_location(const std::string& path);

}  // namespace ctrlgen
