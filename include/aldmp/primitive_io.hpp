#pragma once
// Primitive files: YAML, schema `aldmp-primitive/2` (docs/primitive-format.md); version 1
// files still load (as arc-phase timing, which they were fitted for).
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "aldmp/primitive.hpp"

namespace aldmp {

inline constexpr const char* kPrimitiveFormat = "aldmp-primitive/2";
inline constexpr const char* kPrimitiveFormatV1 = "aldmp-primitive/1";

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

// Many files written atomically with one flush (for batches: an fsync per file costs far more
// than the work). add() writes each to a temporary beside its target; commit() flushes them
// with one syncfs() per folder and renames each over its target. Every target is either
// untouched or complete, never half written; temporaries not committed are removed. A process
// killed with temporaries pending (SIGKILL) cannot remove them: the first add() into a folder
// removes those that processes no longer running left there (".<name>.aldmp-tmp-<pid>-*").
class AtomicFileBatch {
 public:
  AtomicFileBatch() = default;
  ~AtomicFileBatch();
  AtomicFileBatch(const AtomicFileBatch&) = delete;
  AtomicFileBatch& operator=(const AtomicFileBatch&) = delete;
  // Thread-safe. Throws aldmp::Error naming `path` (nothing left behind for it).
  void add(const std::string& path, const std::string& contents);
  struct Failure {
    std::string path;
    std::string message;
  };
  // The targets that could not be put in place (the others are).
  std::vector<Failure> commit();

 private:
  struct Pending {
    std::string temporary;
    std::string target;
  };
  std::mutex mutex_;
  std::vector<Pending> pending_;
  std::set<std::string> swept_;  // folders already swept of stale temporaries
};

}  // namespace aldmp
