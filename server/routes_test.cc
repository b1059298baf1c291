// The route table and schemas/openapi.yaml describe the same API: every route is an operation of
// the document, with the request and response schemas the table names, and those files exist.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "server/http_server.h"
#include "storage/store.h"

namespace a3p::server {
namespace {

// path -> method -> the text of its operation in openapi.yaml (a line scan: paths at two spaces,
// methods at four).
std::map<std::string, std::map<std::string, std::string>> Operations(const std::string& yaml) {
  std::map<std::string, std::map<std::string, std::string>> ops;
  std::istringstream in(yaml);
  std::string line, path, method;
  bool in_paths = false;
  while (std::getline(in, line)) {
    if (line == "paths:") {
      in_paths = true;
      continue;
    }
    if (!in_paths) continue;
    if (line.size() > 3 && line.rfind("  /", 0) == 0 && line.back() == ':') {
      path = line.substr(2, line.size() - 3);
      method.clear();
    } else if (line.size() > 5 && line.rfind("    ", 0) == 0 && line[4] != ' ' &&
               line.back() == ':' && line.find("parameters") == std::string::npos) {
      method = line.substr(4, line.size() - 5);
    } else if (!method.empty()) {
      ops[path][method] += line + "\n";
    }
  }
  return ops;
}

TEST(RoutesTest, EveryRouteIsAnOpenApiOperationWithItsSchemas) {
  std::ifstream f(std::string(A3P_SOURCE_DIR) + "/schemas/openapi.yaml");
  ASSERT_TRUE(f) << "schemas/openapi.yaml";
  std::stringstream buf;
  buf << f.rdbuf();
  const auto ops = Operations(buf.str());
  const auto dir =
      std::filesystem::temp_directory_path() / ("a3p_routes_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  {
    auto service =
        std::move(*Service::Open(std::move(*storage::OpenSqliteStore((dir / "a3p.db").string()))));
    HttpServer server(service.get(), {});
    std::size_t checked = 0;
    for (const HttpServer::RouteInfo& r : server.Routes()) {
      std::string method = r.method;
      for (char& c : method) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      SCOPED_TRACE(r.method + " " + r.pattern);
      const auto p = ops.find(r.pattern);
      ASSERT_NE(p, ops.end()) << "path missing from openapi.yaml";
      const auto m = p->second.find(method);
      ASSERT_NE(m, p->second.end()) << "method missing from openapi.yaml";
      for (const std::string& schema : {r.request_schema, r.response_schema}) {
        if (schema.empty()) continue;
        EXPECT_TRUE(
            std::filesystem::exists(std::string(A3P_SOURCE_DIR) + "/schemas/" + schema + ".json"))
            << schema;
        EXPECT_NE(m->second.find(schema + ".json"), std::string::npos)
            << schema << " not named by the operation";
      }
      ++checked;
    }
    std::size_t documented = 0;
    for (const auto& [path, methods] : ops) documented += methods.size();
    EXPECT_EQ(checked, documented) << "openapi.yaml documents operations the daemon does not serve";
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace a3p::server
