// a3p report (one outcome) and a3p import FILE (a CSV or NDJSON log, streamed).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>

#include "a3p/command_line.h"
#include "clients/tools/cli_command.h"
#include "clients/tools/import_source.h"

namespace a3p::tools {
namespace {

struct ReportArgs {
  TaskArgs task;
  std::string state, approach, report_id, episode, next_state;
  double duration = 0;
  bool end = false;
};

int Report(Context& ctx, const ReportArgs& a) {
  client::Outcome o;
  o.state = a.state;
  o.duration = a.duration;
  if (!a.approach.empty()) o.approach = a.approach;
  if (!a.report_id.empty()) o.report_id = a.report_id;
  if (!a.episode.empty()) o.episode = a.episode;
  if (!a.next_state.empty()) o.next_state = a.next_state;
  o.end = a.end;
  StatusOr<client::IngestAck> ack = ctx.client.Report(a.task.robot, a.task.task, {o});
  if (!ack.ok()) return ctx.out.Fail(ack.status());
  return ctx.out.Answer(ack->json, [&] {
    std::printf("%lld accepted, %lld duplicates\n", static_cast<long long>(ack->accepted),
                static_cast<long long>(ack->duplicates));
    for (const client::Event& e : ack->events) {
      std::printf("  %s: %s %s\n", e.kind.c_str(), e.state.c_str(), e.approach.c_str());
    }
  });
}

// "1 step", "2 steps".
std::string Count(std::int64_t n, const char* noun) {
  return std::to_string(n) + " " + noun + (n == 1 ? "" : "s");
}

struct ImportArgs {
  std::string file, format = "auto";
  client::ImportOptions options;
};

// Streams the file with a progress bar on a terminal, then lists what the daemon refused.
int Import(Context& ctx, const ImportArgs& a) {
  StatusOr<ImportInput> in = OpenImport(a.file, a.format);
  if (!in.ok()) return ctx.out.FileError(a.file == "-" ? "stdin" : a.file, in.status().message());
  const bool tty = isatty(STDERR_FILENO) != 0;
  auto progress = [tty](std::uint64_t sent, std::uint64_t total) {
    if (!tty) return;
    if (total == 0)
      return (void)std::fprintf(stderr, "\r  %.1f MB", static_cast<double>(sent) / 1e6);
    const int width = 40;
    const int filled = static_cast<int>(width * sent / total);
    std::fprintf(stderr, "\r  [%s%s] %3d%%  %.1f/%.1f MB",
                 std::string(static_cast<std::size_t>(filled), '#').c_str(),
                 std::string(static_cast<std::size_t>(width - filled), ' ').c_str(),
                 static_cast<int>(100 * sent / total), static_cast<double>(sent) / 1e6,
                 static_cast<double>(total) / 1e6);
  };
  client::ImportOptions options = a.options;
  if (options.source.empty() && a.file != "-") {
    // A re-import of this file (fixed lines and all) counts each row once.
    std::error_code ec;
    const std::filesystem::path abs = std::filesystem::absolute(a.file, ec);
    options.source = ec ? a.file : abs.lexically_normal().string();
  }
  StatusOr<client::ImportAnswer> r =
      ctx.client.Import(std::move(in->body), in->content_type, options, progress);
  if (tty) std::fputc('\n', stderr);
  if (!r.ok()) return ctx.out.Fail(r.status());
  ctx.out.Answer(r->json, [&] {
    std::printf("%s read: %s stored, %lld already known, %lld rejected\n",
                Count(r->rows, "row").c_str(), Count(r->accepted, "step").c_str(),
                static_cast<long long>(r->duplicates), static_cast<long long>(r->rejected_count));
    if (r->episodes_refused > 0) {
      std::printf(
          "  %lld episodes left out whole for a rejected row (%lld more rows): their steps "
          "would have been joined into transitions no robot made\n",
          static_cast<long long>(r->episodes_refused),
          static_cast<long long>(r->episode_rows_refused));
    }
    if (!r->ignored_columns.empty()) {
      std::string names;
      for (const std::string& c : r->ignored_columns) names += (names.empty() ? "" : ", ") + c;
      std::printf("  columns ignored: %s\n", names.c_str());
    }
    if (r->unkeyed > 0) {
      std::printf(
          "  %s without a report id and no --source: importing them again counts them "
          "again\n",
          Count(r->unkeyed, "step").c_str());
    }
    for (const auto& x : r->rejected) {
      std::printf("  line %lld%s%s: %s\n", static_cast<long long>(x.line),
                  x.field.empty() ? "" : " ", x.field.c_str(), x.reason.c_str());
    }
    const auto listed = static_cast<std::int64_t>(r->rejected.size());
    if (r->rejected_count > listed) {
      std::printf("  ... and %lld more rejected rows\n",
                  static_cast<long long>(r->rejected_count - listed));
    }
  });
  return r->rejected_count > 0 ? kPartial : kDone;
}

}  // namespace

void AddReportCommands(Commands& c) {
  auto imp = std::make_shared<ImportArgs>();
  CLI::App* import = c.Add(nullptr, "import", "stream a CSV or NDJSON file of logged durations",
                           [imp](Context& ctx) { return Import(ctx, *imp); });
  import->add_option("FILE", imp->file, "the file; - for stdin")->required();
  import
      ->add_option("--mode", imp->options.mode,
                   "strict: one bad row and nothing is imported; skip: bad rows are left out "
                   "and listed, an episode with one left out whole (exit 7)")
      ->check(CLI::IsMember({"strict", "skip"}))
      ->capture_default_str();
  import
      ->add_option("--format", imp->format,
                   "auto: by the extension (.csv; .ndjson .jsonl .json), else by the content")
      ->check(CLI::IsMember({"auto", "csv", "ndjson"}))
      ->capture_default_str();
  import->add_option("--source", imp->options.source,
                     "the log's origin, which rows without a report id are keyed by (default: "
                     "the file's absolute path): importing it again counts each row once");
  import->add_option("--columns", imp->options.columns,
                     "CSV: the header's names for fields, e.g. robot=robot_id,duration=secs");

  auto rep = std::make_shared<ReportArgs>();
  CLI::App* report = c.Add(nullptr, "report", "report one outcome: the time an approach took",
                           [rep](Context& ctx) { return Report(ctx, *rep); });
  AddTaskFlags(report, &rep->task);
  report->add_option("--state", rep->state, "the state")->required();
  report->add_option("--approach", rep->approach,
                     "the approach (none: a plain state, with --episode)");
  report->add_option("--duration", rep->duration, "seconds")->required()->check(a3p::Positive());
  report->add_option("--report-id", rep->report_id, "makes a resend harmless (counted once)");
  report->add_option("--episode", rep->episode, "the episode it belongs to");
  report->add_option("--next-state", rep->next_state, "the state it led to");
  report->add_flag("--end", rep->end, "the last step of its episode");
}

}  // namespace a3p::tools
