// The one byte codec of every stored blob: table and task snapshots (core/codec.h,
// server/service/snapshot.h) and the report-id hash chunks (storage/). Little-endian 64-bit
// integers, IEEE-754 doubles as their bits, length-prefixed strings. The reader never reads past
// its buffer: every call says whether it had the bytes.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "core/moments.h"

namespace a3p::core {

class ByteWriter {
 public:
  explicit ByteWriter(std::string* out) : out_(out) {}
  void Int(std::int64_t v);
  void Uint64(std::uint64_t v);
  void Double(double v);
  void String(std::string_view s);
  void Moments(const core::Moments& m);

 private:
  std::string* out_;
};

class ByteReader {
 public:
  explicit ByteReader(std::string_view in) : in_(in) {}
  bool Int(std::int64_t* v);
  bool Uint64(std::uint64_t* v);
  std::size_t remaining() const { return in_.size(); }
  bool Double(double* v);
  bool String(std::string* s);
  // A string's bytes in place (valid while the input is).
  bool View(std::string_view* s);
  bool Moments(core::Moments* m);
  // A count of items of at least `bytes_each` bytes that the bytes left can hold (a corrupt count
  // cannot make a reader allocate more than its input).
  bool Count(std::size_t bytes_each, std::size_t* n);
  bool done() const { return in_.empty(); }

 private:
  std::string_view in_;
};

}  // namespace a3p::core
