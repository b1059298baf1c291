// The route table and the OpenAPI description describe the same API: every route is an
// operation of the bundled document a3pd serves (schemas/openapi_embed.h), with the request and
// response schemas the table names, and the document has no operation the daemon lacks.
#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>

#include "schemas/openapi_embed.h"
#include "server/http/http_server.h"
#include "storage/store.h"

namespace a3p::server {
namespace {

// The component the bundler names a schema file: "task-list" -> TaskList.
std::string ComponentRef(const std::string& file) {
  std::string name;
  bool up = true;
  for (char c : file) {
    if (c == '-') {
      up = true;
      continue;
    }
    name += up ? static_cast<char>(std::toupper(static_cast<unsigned char>(c))) : c;
    up = false;
  }
  return "#/components/schemas/" + name;
}

TEST(RoutesTest, EveryRouteIsAnOpenApiOperationWithItsSchemas) {
  const nlohmann::json api = nlohmann::json::parse(schemas::OpenApiJson());
  ASSERT_EQ(api.value("openapi", ""), "3.1.0");
  const nlohmann::json& paths = api.at("paths");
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
      ASSERT_TRUE(paths.contains(r.pattern)) << "path missing from openapi.yaml";
      ASSERT_TRUE(paths[r.pattern].contains(method)) << "method missing from openapi.yaml";
      const nlohmann::json& op = paths[r.pattern][method];
      EXPECT_FALSE(op.value("summary", "").empty());
      EXPECT_FALSE(op.value("description", "").empty());
      EXPECT_FALSE(op.value("tags", nlohmann::json::array()).empty());
      const std::string text = op.dump();
      for (const std::string& schema : {r.request_schema, r.response_schema}) {
        if (schema.empty()) continue;
        EXPECT_NE(text.find("\"" + ComponentRef(schema) + "\""), std::string::npos)
            << schema << " not named by the operation";
      }
      ++checked;
    }
    std::size_t documented = 0;
    for (const auto& [path, item] : paths.items()) {
      for (const auto& [key, value] : item.items()) documented += key != "parameters";
    }
    EXPECT_EQ(checked, documented) << "openapi.yaml documents operations the daemon does not serve";
  }
  std::filesystem::remove_all(dir);
}

// A route refuses every query parameter it does not name, so the description must name exactly
// the same ones (a parameter documented but refused, or taken but undocumented, is a bug).
TEST(RoutesTest, EachRouteTakesTheQueryParametersItsOperationDescribes) {
  const nlohmann::json api = nlohmann::json::parse(schemas::OpenApiJson());
  auto resolve = [&](const nlohmann::json& p) -> const nlohmann::json& {
    if (!p.contains("$ref")) return p;
    return api.at(nlohmann::json::json_pointer(p["$ref"].get<std::string>().substr(1)));
  };
  const auto dir =
      std::filesystem::temp_directory_path() / ("a3p_params_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  {
    auto service =
        std::move(*Service::Open(std::move(*storage::OpenSqliteStore((dir / "a3p.db").string()))));
    HttpServer server(service.get(), {});
    for (const HttpServer::RouteInfo& r : server.Routes()) {
      std::string method = r.method;
      for (char& c : method) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      SCOPED_TRACE(r.method + " " + r.pattern);
      const nlohmann::json& item = api["paths"][r.pattern];
      std::set<std::string> documented;
      for (const nlohmann::json* list : {&item, &item[method]}) {
        for (const nlohmann::json& p : list->value("parameters", nlohmann::json::array())) {
          const nlohmann::json& param = resolve(p);
          if (param.value("in", "") == "query") documented.insert(param["name"].get<std::string>());
        }
      }
      EXPECT_EQ(std::set<std::string>(r.params.begin(), r.params.end()), documented);
    }
  }
  std::filesystem::remove_all(dir);
}

// Self-contained: every reference points into the document itself.
TEST(RoutesTest, TheBundledDescriptionHasNoExternalReference) {
  const nlohmann::json api = nlohmann::json::parse(schemas::OpenApiJson());
  std::size_t refs = 0;
  std::function<void(const nlohmann::json&)> walk = [&](const nlohmann::json& j) {
    if (j.is_object()) {
      for (const auto& [k, v] : j.items()) {
        if (k == "$ref") {
          ++refs;
          const std::string ref = v.get<std::string>();
          ASSERT_EQ(ref.rfind("#/", 0), 0u) << ref;
          const nlohmann::json::json_pointer p(ref.substr(1));
          EXPECT_TRUE(api.contains(p)) << ref << " resolves to nothing";
        } else {
          walk(v);
        }
      }
    } else if (j.is_array()) {
      for (const auto& v : j) walk(v);
    }
  };
  walk(api);
  EXPECT_GT(refs, 100u);
}

}  // namespace
}  // namespace a3p::server
