// Domain: a simulated task, read from a JSON file (format: docs/domains.md).
//
// A domain is the ground truth a simulator draws from: per learning state, per approach, the true
// outcome modes (probability, N(mean, sd)) and where the approach leads; plain states have one
// duration distribution. The corridor of docs/contract.md §6 is domains/corridor.json.
//
// Thread safety: an immutable value once parsed.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "a3p/status.h"

namespace a3p::sim {

struct ModeSpec {
  double probability = 0.0;
  double mean = 0.0;
  double sd = 0.0;
  std::string label;
};

struct Transition {
  int state = -1;  // index into Domain::states; -1 ends the task
  double probability = 0.0;
};

struct ApproachSpec {
  std::string name;
  std::vector<ModeSpec> modes;
  std::vector<Transition> next;
};

struct StateSpec {
  std::string name;
  std::vector<ApproachSpec> approaches;  // empty for a plain state
  ModeSpec duration;                     // plain states only
  std::vector<Transition> next;          // plain states only
  bool learning() const { return !approaches.empty(); }
};

struct Domain {
  std::string name;
  std::string description;
  int start = 0;
  std::vector<StateSpec> states;

  int Index(std::string_view state) const;
  int ApproachIndex(int state, std::string_view approach) const;
  // The number of true (state, approach, mode) entries: what a learner should end with.
  int TrueEntries() const;
};

// Parses and validates a domain. InvalidArgument names the offending field as a JSON pointer.
StatusOr<Domain> ParseDomain(std::string_view json);
StatusOr<Domain> LoadDomain(const std::string& path);
// The path of a bundled domain file ("corridor" -> <source>/domains/corridor.json, or
// $A3P_DOMAINS/corridor.json when that is set).
std::string BundledDomainPath(std::string_view name);

}  // namespace a3p::sim
