// Every JSON request body parser (outcomes, episode, task definition, import line, stored
// definition): any bytes give an answer or a problem, never a crash, a leak or undefined
// behaviour. The first byte picks the parser.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "server/service/definition_codec.h"
#include "server/service/types.h"
#include "server/wire/limits.h"
#include "server/wire/wire.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  using namespace a3p::server;
  const std::string_view body(reinterpret_cast<const char*>(data + 1), size - 1);
  const Limits limits;
  switch (data[0] % 5) {
    case 0: {
      std::vector<StepIn> steps;
      (void)wire::ParseOutcomes(body, limits, &steps);
      break;
    }
    case 1: {
      std::vector<StepIn> steps;
      (void)wire::ParseEpisode(body, limits, &steps);
      break;
    }
    case 2: {
      TaskDefinition def;
      (void)wire::ParseDefinition(body, limits, &def);
      break;
    }
    case 3: {
      ImportRow row;
      bool identified = false;
      (void)wire::ParseImportLine(body, limits, &row, &identified);
      break;
    }
    default:
      (void)DecodeStoredDefinition(body);
  }
  return 0;
}
