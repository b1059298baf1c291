#include "core/learner.h"

#include <algorithm>

namespace a3p::core {

std::unique_ptr<ModeLearner> MakePaperLearner(const LearnerOptions& options);
std::unique_ptr<ModeLearner> MakeRobustLearner(const LearnerOptions& options);

std::string_view ProfileName(Profile p) { return p == Profile::kPaper ? "paper" : "robust"; }

std::optional<Profile> ParseProfile(std::string_view name) {
  if (name == "paper") return Profile::kPaper;
  if (name == "robust") return Profile::kRobust;
  return std::nullopt;
}

std::unique_ptr<ModeLearner> MakeLearner(Profile profile, const LearnerOptions& options) {
  return profile == Profile::kPaper ? MakePaperLearner(options) : MakeRobustLearner(options);
}

std::vector<Component> ModeLearner::Mixture() const {
  std::vector<Component> out;
  for (const ModeInfo& m : Modes()) out.push_back({m.probability, m.mean, m.sd, m.outlier});
  return out;
}

std::int64_t ModeLearner::OutlierCount() const {
  std::int64_t n = 0;
  for (const ModeInfo& m : Modes()) n += m.outlier ? m.n : 0;
  return n;
}

std::int64_t ModeLearner::Count() const {
  std::int64_t n = 0;
  for (const ModeInfo& m : Modes()) n += m.n;
  return n;
}

void EncodeDriftInfo(const DriftInfo& d, ByteWriter& w) {
  w.Int(d.at);
  w.Int(d.direction);
  w.Int(d.adapted ? 1 : 0);
  for (const RegimeSummary* s : {&d.before, &d.after}) {
    w.Int(s->n);
    w.Double(s->mean);
    w.Double(s->sd);
  }
}

bool DecodeDriftInfo(ByteReader& r, DriftInfo* d) {
  std::int64_t direction, adapted;
  if (!r.Int(&d->at) || !r.Int(&direction) || !r.Int(&adapted)) return false;
  for (RegimeSummary* s : {&d->before, &d->after}) {
    if (!r.Int(&s->n) || !r.Double(&s->mean) || !r.Double(&s->sd)) return false;
  }
  d->direction = static_cast<int>(direction);
  d->adapted = adapted != 0;
  return true;
}

namespace internal {

void FinishModes(std::vector<ModeInfo>& modes) {
  std::sort(modes.begin(), modes.end(),
            [](const ModeInfo& a, const ModeInfo& b) { return a.mean < b.mean; });
  std::int64_t total = 0;
  for (const ModeInfo& m : modes) total += m.n;
  const ModeInfo* main = nullptr;
  for (ModeInfo& m : modes) {
    m.probability = total == 0 ? 0.0 : static_cast<double>(m.n) / static_cast<double>(total);
    if (main == nullptr || m.n > main->n) main = &m;
  }
  for (ModeInfo& m : modes) {
    m.outlier = main != nullptr && &m != main && m.mean > main->mean + 4.0 * main->sd;
  }
}

}  // namespace internal
}  // namespace a3p::core
