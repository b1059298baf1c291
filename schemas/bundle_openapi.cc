// bundle_openapi: schemas/openapi.yaml and the files it refers to, as one self-contained
// OpenAPI document (JSON), plus a C++ file that embeds it in a3pd (served at /v1/openapi.json).
//
//   bundle_openapi SCHEMA_DIR OUT.json OUT.cc
//
// The description is written as many files so that people read and tools check each body on its
// own; a client generator wants one document with no external reference. Each referenced file
// becomes a component: `decision.json` -> #/components/schemas/Decision, `common.json#/$defs/id`
// -> #/components/schemas/Id, `examples/decision.json` -> #/components/examples/Decision. `$id`
// and `$schema` are dropped (a component's `$id` would change the base of the references in it).
// Deterministic: the same sources give the same bytes. Any reference it cannot resolve, or two
// definitions that would take the same name, fails the build.
#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>

namespace {

using ojson = nlohmann::ordered_json;
namespace fs = std::filesystem;

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + p.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// YAML's core schema for plain scalars; quoted scalars (tag "!") stay strings.
ojson Scalar(const YAML::Node& n) {
  const std::string& v = n.Scalar();
  if (n.Tag() == "!") return v;
  static const std::regex kInt(R"([-+]?[0-9]+)");
  static const std::regex kFloat(R"([-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?)");
  if (v == "null" || v == "~" || v.empty()) return nullptr;
  if (v == "true") return true;
  if (v == "false") return false;
  if (std::regex_match(v, kInt)) return std::stoll(v);
  if (std::regex_match(v, kFloat)) return std::stod(v);
  return v;
}

ojson FromYaml(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Map: {
      ojson o = ojson::object();
      for (const auto& kv : n) o[kv.first.as<std::string>()] = FromYaml(kv.second);
      return o;
    }
    case YAML::NodeType::Sequence: {
      ojson a = ojson::array();
      for (const auto& item : n) a.push_back(FromYaml(item));
      return a;
    }
    case YAML::NodeType::Scalar:
      return Scalar(n);
    default:
      return nullptr;
  }
}

// "task-list" -> "TaskList", "policy_map" -> "PolicyMap".
std::string Pascal(const std::string& s) {
  std::string out;
  bool up = true;
  for (char c : s) {
    if (c == '-' || c == '_' || c == '.') {
      up = true;
    } else {
      out += up ? static_cast<char>(std::toupper(static_cast<unsigned char>(c))) : c;
      up = false;
    }
  }
  return out;
}

class Bundler {
 public:
  explicit Bundler(fs::path dir) : dir_(std::move(dir)) {}

  ojson Bundle() {
    ojson api = FromYaml(YAML::LoadFile((dir_ / "openapi.yaml").string()));
    Rewrite(api, "");
    // Components are added while rewriting (a schema refers to others): loop until none is new.
    while (!pending_.empty()) {
      const std::string file = *pending_.begin();
      pending_.erase(pending_.begin());
      AddFile(file);
    }
    ojson& components = api["components"];
    for (auto& [kind, named] : components_) {
      for (auto& [name, value] : named) components[kind][name] = std::move(value);
    }
    return api;
  }

 private:
  bool IsExample(const std::string& file) const { return file.starts_with("examples/"); }

  // The component a reference `file#pointer` (file relative to dir_) resolves to.
  std::string Target(const std::string& file, const std::string& pointer) {
    const std::string stem = fs::path(file).stem().string();
    std::string name;
    if (pointer.empty()) {
      name = Pascal(stem);
    } else if (pointer.starts_with("/$defs/") && pointer.find('/', 7) == std::string::npos) {
      name = (stem == "common" ? "" : Pascal(stem)) + Pascal(pointer.substr(7));
    } else {
      throw std::runtime_error("unsupported reference " + file + "#" + pointer);
    }
    const std::string kind = IsExample(file) ? "examples" : "schemas";
    const std::string key = file + "#" + pointer;
    auto [it, fresh] = names_.emplace(kind + "/" + name, key);
    if (!fresh && it->second != key) {
      throw std::runtime_error(key + " and " + it->second + " both map to " + name);
    }
    if (!loaded_.contains(file)) pending_.insert(file);
    return "#/components/" + kind + "/" + name;
  }

  // Rewrites every $ref of `j`, found in file `from` ("" for openapi.yaml itself).
  void Rewrite(ojson& j, const std::string& from) {
    if (j.is_array()) {
      for (ojson& x : j) Rewrite(x, from);
      return;
    }
    if (!j.is_object()) return;
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (it.key() == "$ref" && it->is_string()) {
        const std::string ref = it->get<std::string>();
        const std::size_t hash = ref.find('#');
        std::string file = ref.substr(0, hash);
        const std::string pointer = hash == std::string::npos ? "" : ref.substr(hash + 1);
        if (file.empty() && from.empty()) continue;  // already internal to openapi.yaml
        if (file.empty()) file = from;
        file = (fs::path(from).parent_path() / file).lexically_normal().generic_string();
        if (!fs::exists(dir_ / file)) throw std::runtime_error("no file for $ref " + ref);
        *it = Target(file, pointer);
      } else {
        Rewrite(*it, from);
      }
    }
  }

  void AddFile(const std::string& file) {
    loaded_.insert(file);
    ojson doc = ojson::parse(ReadFile(dir_ / file));
    Rewrite(doc, file);
    const std::string stem = fs::path(file).stem().string();
    if (IsExample(file)) {
      components_["examples"][Pascal(stem)] = std::move(doc);
      return;
    }
    if (doc.contains("$defs")) {
      for (auto& [def, schema] : doc["$defs"].items()) {
        const std::string name = (stem == "common" ? "" : Pascal(stem)) + Pascal(def);
        components_["schemas"][name] = std::move(schema);
      }
      doc.erase("$defs");
    }
    doc.erase("$id");
    doc.erase("$schema");
    // common.json is only a set of definitions; other files are bodies.
    if (stem != "common") components_["schemas"][Pascal(stem)] = std::move(doc);
  }

  fs::path dir_;
  std::set<std::string> pending_, loaded_;
  std::map<std::string, std::string> names_;                        // kind/name -> file#pointer
  std::map<std::string, std::map<std::string, ojson>> components_;  // kind -> name -> value
};

// The C++ file that embeds `text` (as bytes: a raw string could meet its own delimiter).
std::string Embed(const std::string& text) {
  std::string out =
      "// Generated by schemas/bundle_openapi.cc from schemas/openapi.yaml: do not edit.\n"
      "#include \"schemas/openapi_embed.h\"\n\nnamespace a3p::schemas {\nnamespace {\n"
      "constexpr char kBytes[] = {";
  char buf[8];
  for (std::size_t i = 0; i < text.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s%d,", i % 24 == 0 ? "\n" : "",
                  static_cast<signed char>(text[i]));
    out += buf;
  }
  out +=
      "0};\n}  // namespace\n\nstd::string_view OpenApiJson() { return {kBytes, sizeof kBytes - "
      "1}; }\n\n}  // namespace a3p::schemas\n";
  return out;
}

void WriteIfChanged(const fs::path& p, const std::string& text) {
  if (fs::exists(p) && ReadFile(p) == text) return;  // keeps the dependants from rebuilding
  std::ofstream(p, std::ios::binary) << text;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: bundle_openapi SCHEMA_DIR OUT.json OUT.cc\n");
    return 2;
  }
  try {
    const std::string json = Bundler(argv[1]).Bundle().dump(1) + "\n";
    WriteIfChanged(argv[2], json);
    WriteIfChanged(argv[3], Embed(json));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bundle_openapi: %s\n", e.what());
    return 1;
  }
  return 0;
}
