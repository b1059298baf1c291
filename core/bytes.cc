#include "core/bytes.h"

#include <cstring>

namespace a3p::core {

void ByteWriter::Uint64(std::uint64_t v) {
  char b[8];  // little-endian, whatever the machine's order; one append, not eight
  for (int i = 0; i < 8; ++i) b[i] = static_cast<char>((v >> (8 * i)) & 0xff);
  out_->append(b, sizeof b);
}
void ByteWriter::Int(std::int64_t v) { Uint64(static_cast<std::uint64_t>(v)); }
void ByteWriter::Double(double v) {
  std::int64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  Int(bits);
}
void ByteWriter::String(std::string_view s) {
  Int(static_cast<std::int64_t>(s.size()));
  out_->append(s);
}
void ByteWriter::Moments(const core::Moments& m) {
  Int(m.n());
  Double(m.mean());
  Double(m.m2());
}

bool ByteReader::Uint64(std::uint64_t* v) {
  if (in_.size() < 8) return false;
  std::uint64_t u = 0;
  for (std::size_t i = 0; i < 8; ++i)
    u |= std::uint64_t{static_cast<unsigned char>(in_[i])} << (8 * i);
  *v = u;
  in_.remove_prefix(8);
  return true;
}
bool ByteReader::Int(std::int64_t* v) {
  std::uint64_t u;
  if (!Uint64(&u)) return false;
  *v = static_cast<std::int64_t>(u);
  return true;
}
bool ByteReader::Count(std::size_t bytes_each, std::size_t* n) {
  std::int64_t v;
  if (!Int(&v) || v < 0 || static_cast<std::uint64_t>(v) > remaining() / bytes_each) return false;
  *n = static_cast<std::size_t>(v);
  return true;
}
bool ByteReader::Double(double* v) {
  std::int64_t bits;
  if (!Int(&bits)) return false;
  std::memcpy(v, &bits, sizeof bits);
  return true;
}
bool ByteReader::String(std::string* s) {
  std::string_view v;
  if (!View(&v)) return false;
  s->assign(v);
  return true;
}
bool ByteReader::View(std::string_view* s) {
  std::int64_t n;
  if (!Int(&n) || n < 0 || static_cast<std::uint64_t>(n) > in_.size()) return false;
  *s = in_.substr(0, static_cast<std::size_t>(n));
  in_.remove_prefix(static_cast<std::size_t>(n));
  return true;
}
bool ByteReader::Moments(core::Moments* m) {
  std::int64_t n;
  double mean, m2;
  if (!Int(&n) || !Double(&mean) || !Double(&m2) || n < 0) return false;
  *m = core::Moments::FromParts(n, mean, m2);
  return true;
}

}  // namespace a3p::core
