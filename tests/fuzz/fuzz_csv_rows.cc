// The CSV import: the first line is the header (with a column mapping when it starts with '#':
// "#robot=rid,task=t"), every later line a row.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "server/wire/csv.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace a3p::server;
  std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::size_t nl = text.find('\n');
  CsvLayout::Mapping mapping;
  if (text.starts_with("#")) {
    if (CsvLayout::ParseMapping(text.substr(1, nl == std::string_view::npos ? nl : nl - 1),
                                &mapping)) {
      return 0;  // a bad mapping: refused
    }
    if (nl == std::string_view::npos) return 0;
    text.remove_prefix(nl + 1);
  }
  const std::size_t header_end = text.find('\n');
  CsvLayout layout;
  if (CsvLayout::Parse(text.substr(0, header_end), mapping, &layout)) return 0;  // refused
  if (header_end == std::string_view::npos) return 0;
  text.remove_prefix(header_end + 1);
  while (!text.empty()) {
    const std::size_t end = std::min(text.find('\n'), text.size());
    ImportRow row;
    std::string field, reason;
    bool identified = false;
    (void)layout.Row(text.substr(0, end), &row, &field, &reason, &identified);
    text.remove_prefix(std::min(end + 1, text.size()));
  }
  return 0;
}
