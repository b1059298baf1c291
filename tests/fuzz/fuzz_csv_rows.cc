// The CSV import: the first line is the header, every later line a row.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "server/wire/csv.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace a3p::server;
  std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::size_t nl = text.find('\n');
  CsvLayout layout;
  if (CsvLayout::Parse(text.substr(0, nl), &layout)) return 0;  // a bad header: refused
  if (nl == std::string_view::npos) return 0;
  text.remove_prefix(nl + 1);
  while (!text.empty()) {
    const std::size_t end = std::min(text.find('\n'), text.size());
    ImportRow row;
    std::string field, reason;
    (void)layout.Row(text.substr(0, end), &row, &field, &reason);
    text.remove_prefix(std::min(end + 1, text.size()));
  }
  return 0;
}
