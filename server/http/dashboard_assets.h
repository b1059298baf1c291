// The dashboard's files (clients/dashboard, built by esbuild), embedded in a3pd at build time by
// server/http/embed_assets.cc: the page needs nothing from the network at run time.
#pragma once

#include <span>
#include <string_view>

namespace a3p::server::dashboard {

struct Asset {
  std::string_view path;  // as served: "/" (the page), "/ui/app.js", ...
  std::string_view type;  // Content-Type
  std::string_view body;
  std::string_view etag;  // a hash of the body, quoted
};

// The asset served at `path`, or null.
const Asset* Find(std::string_view path);
// Every asset (for the size check and the tests).
std::span<const Asset> All();

}  // namespace a3p::server::dashboard
