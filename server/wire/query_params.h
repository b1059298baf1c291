// Typed query parameters of one request: each reader records at most one problem per parameter
// as a /query/NAME field error, so a handler reads every parameter, then answers all the
// problems at once. Unknown and repeated parameters are refused by the dispatcher before the
// handler runs (server/http/routes.h lists each route's parameters).
#pragma once

#include <initializer_list>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/wire/problem.h"

namespace a3p::server {

class QueryParams {
 public:
  explicit QueryParams(const std::multimap<std::string, std::string>& params) : params_(params) {}

  std::optional<std::string> Id(const char* name, bool required);
  // A number in [lo, hi] (open at lo when `open_lo`); `rule` is the message when it is not.
  std::optional<double> Number(const char* name, bool required, double lo, double hi, bool open_lo,
                               const char* rule);
  // A whole number in [lo, hi].
  std::optional<int> Int(const char* name, int lo, int hi);
  std::optional<bool> Bool(const char* name);
  // One of `values`; `fallback` when absent.
  std::optional<std::string> Enum(const char* name, std::initializer_list<const char*> values,
                                  const char* fallback);
  // Distinct ids separated by commas, at most `max`.
  std::vector<std::string> IdList(const char* name, std::size_t max);

  // The parameter as given, or null when absent.
  const std::string* Raw(const char* name) const { return Find(name); }

  // Adds a problem of a parameter (a rule that joins several).
  void Error(const char* name, std::string message);
  // The 400 answer to every problem recorded; nullopt when there was none.
  std::optional<Problem> Problems() const;

 private:
  const std::string* Find(const char* name) const;
  const std::multimap<std::string, std::string>& params_;
  std::vector<FieldError> errors_;
};

}  // namespace a3p::server
