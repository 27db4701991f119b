#pragma once
// Primitive files: YAML, schema `aldmp-primitive/1` (docs/primitive-format.md).
#include <string>

#include "aldmp/primitive.hpp"

namespace aldmp {

inline constexpr const char* kPrimitiveFormat = "aldmp-primitive/1";

// The YAML text of a primitive: doubles with 17 significant digits, so that
// parse(to_yaml(p)) == p exactly.
std::string to_yaml(const Primitive& primitive);
// Throws aldmp::Error naming `source`, the line and the key.
Primitive primitive_from_yaml(const std::string& text, const std::string& source = "<string>");

// Written atomically: a temporary file in the same folder, flushed, then renamed over `path`.
// On any error nothing is left behind and an existing file is untouched.
void save_primitive(const Primitive& primitive, const std::string& path);
Primitive load_primitive(const std::string& path);

// Writes `contents` to `path` atomically (temporary file + fsync + rename).
void write_file_atomically(const std::string& path, const std::string& contents);

}  // namespace aldmp
