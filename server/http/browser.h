// What browsers need of a3pd's answers: CORS for configured origins (preflights answered),
// validators (ETag, 304 on If-None-Match) and Cache-Control on query answers, and the page's
// own files (server/http/dashboard_assets.h) with their security headers. Pure functions of values;
// server/http/http_server.cc applies them.
//
// Compression: gzip when the client accepts it (see Compress).
//
// Caching: a GET's 200 answer gets a strong ETag (a hash of its bytes) and
// `Cache-Control: private, no-cache` (a cache may keep it but must ask again: the next outcome
// changes it; private because it may need a token); a random draw (exploration) and every
// error get `no-store`.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "server/http/exchange.h"

namespace a3p::server {

// The value of Access-Control-Allow-Origin for a request's Origin header: the origin itself
// when it is configured (or "*" is), else empty (no CORS headers: the browser refuses).
std::string AllowedOrigin(const std::vector<std::string>& configured, std::string_view origin);

// The CORS headers of an answer to an allowed origin.
void AddCorsHeaders(const std::string& origin, Reply& r);

// The answer to OPTIONS on a path whose methods are `allowed`: 204 with Allow, and when the
// origin is allowed, the preflight's Access-Control-Allow-* headers.
void AnswerOptions(const std::vector<std::string>& allowed, const std::string& origin, Reply& r);

// Adds ETag and Cache-Control to a GET's answer; turns it into 304 when `if_none_match` names
// its ETag. REQUIRES: not streamed.
void AddValidators(std::string_view if_none_match, Reply& r);

// The dashboard's file at `path` ("/" or "/ui/..."), with its headers; false when the path is
// not the dashboard's (then nothing is set).
bool ServeAsset(std::string_view path, std::string_view if_none_match, Reply& r);

// Compresses the answer with gzip when the client accepts it and it is large enough to gain
// (1 kB): a3pd's own compression, fast (zlib level 1; the dashboard's files once, at level 9),
// since cpp-httplib's is not used (server/net/transport.cc). The ETag of a compressed answer ends
// in "-gz" (another representation).
void Compress(std::string_view accept_encoding, Reply& r);

// FNV-1a 64 of the bytes, quoted: an ETag.
std::string EtagOf(std::string_view bytes);

}  // namespace a3p::server
