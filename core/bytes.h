// Byte-level writer and reader for snapshots (little-endian int64, IEEE-754 doubles,
// length-prefixed strings). The reader never reads past its buffer: every call says whether it
// had the bytes.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "core/moments.h"

namespace a3p::core {

namespace internal {

class Writer {
 public:
  explicit Writer(std::string* out) : out_(out) {}
  void Int(std::int64_t v);
  void Double(double v);
  void String(std::string_view s);
  void Moments(const core::Moments& m);

 private:
  std::string* out_;
};

class Reader {
 public:
  explicit Reader(std::string_view in) : in_(in) {}
  bool Int(std::int64_t* v);
  bool Double(double* v);
  bool String(std::string* s);
  bool Moments(core::Moments* m);
  bool done() const { return in_.empty(); }

 private:
  std::string_view in_;
};

}  // namespace internal

}  // namespace a3p::core
