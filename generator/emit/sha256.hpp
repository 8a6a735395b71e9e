#pragma once
#include <string>
namespace ctrlgen {
// Hex SHA-256 of bytes (FIPS 180-4), for the spec hash in generated headers.
std::string sha256_hex(const std::string& bytes);
}  // namespace ctrlgen
