// a3p health (the container's probe) and a3p backup --out FILE (docs/ops.md, "Backup and
// restore").
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <thread>

#include "a3p/command_line.h"
#include "clients/tools/cli_command.h"

namespace a3p::tools {
namespace {

// GET /readyz within `timeout` seconds, without retries: exit 0 ready, 3 no answer, 5 not ready.
// With `wait` > 0 it asks again every half second until ready or `wait` seconds have passed (a
// deployment script's "until it is up"), then answers as the last try did. https on loopback is
// not verified (a probe checks liveness, not identity).
int Health(Context& ctx, double timeout, double wait) {
  client::ClientOptions options = ctx.options;
  options.retries = 0;
  options.timeout_seconds = timeout;
  options.loopback_unverified = true;
  const std::string url = options.server;
  client::Client c(std::move(options));
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait);
  Status s = c.Health();
  while (!s.ok() && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    s = c.Health();
  }
  if (!s.ok()) return ctx.out.Fail(s);
  return ctx.out.Answer("{\"status\":\"ready\",\"url\":\"" + url + "\"}",
                        [&] { std::printf("ready: %s\n", url.c_str()); });
}

// A consistent copy of the daemon's database written to `file` (which must not exist).
int Backup(Context& ctx, const std::string& file) {
  if (::access(file.c_str(), F_OK) == 0) {
    return ctx.out.FileError(file, "it exists (a backup never overwrites a file)", /*write=*/true);
  }
  const bool tty = isatty(STDERR_FILENO) != 0;
  StatusOr<client::BackupAnswer> b = ctx.client.Backup(file, [tty](std::uint64_t got) {
    if (tty) std::fprintf(stderr, "\r  %.1f MB", static_cast<double>(got) / 1e6);
  });
  if (tty) std::fputc('\n', stderr);
  if (!b.ok()) return ctx.out.Fail(b.status());
  const std::string json = "{\"file\":\"" + file + "\",\"bytes\":" + std::to_string(b->bytes) +
                           ",\"steps\":" + std::to_string(b->steps) +
                           ",\"last_log_id\":" + std::to_string(b->last_log_id) + "}";
  return ctx.out.Answer(json, [&] {
    std::printf("backed up %lld steps (log ids up to %lld) to %s, %lld bytes\n",
                static_cast<long long>(b->steps), static_cast<long long>(b->last_log_id),
                file.c_str(), static_cast<long long>(b->bytes));
  });
}

}  // namespace

void AddOpsCommands(Commands& c) {
  auto timeout = std::make_shared<double>(3.0);
  auto wait = std::make_shared<double>(0.0);
  CLI::App* health =
      c.Add(nullptr, "health",
            "is the daemon ready? (the container's probe: exit 0 ready, 3 no answer, 5 not)",
            [timeout, wait](Context& ctx) { return Health(ctx, *timeout, *wait); });
  health->add_option("--timeout", *timeout, "seconds to wait for each answer")
      ->check(a3p::Positive())
      ->capture_default_str();
  health->add_option("--wait", *wait, "keep asking for up to this many seconds until ready")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();

  auto out = std::make_shared<std::string>();
  CLI::App* backup =
      c.Add(nullptr, "backup", "write a consistent copy of the daemon's database to a file (admin)",
            [out](Context& ctx) { return Backup(ctx, *out); });
  backup->add_option("--out", *out, "the file to write (must not exist)")->required();
}

}  // namespace a3p::tools
