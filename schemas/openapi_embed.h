// The bundled OpenAPI description (schemas/openapi.yaml with every file it refers to, as one
// JSON document), embedded in the binary at build by schemas/bundle_openapi.cc.
#pragma once

#include <string_view>

namespace a3p::schemas {

// The document's bytes (UTF-8 JSON), valid for the life of the program.
std::string_view OpenApiJson();

}  // namespace a3p::schemas
