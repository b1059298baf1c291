// POST /v1/import: the body is streamed line by line (never held whole) through the CSV or NDJSON
// row parser into an ImportSession (server/service/import_session.h). docs/api.md, "Import", is the
// contract: strict mode imports nothing when a row is bad, skip mode lists the bad rows.
#include "server/http/handlers.h"
#include "server/service/import_session.h"
#include "server/wire/csv.h"
#include "server/wire/query_params.h"
#include "server/wire/wire.h"

namespace a3p::server {
namespace {

// Splits a stream of chunks into lines of at most `max` bytes, without holding more than one line.
class LineSplitter {
 public:
  explicit LineSplitter(std::size_t max) : max_(max) {}
  // Feeds one chunk; `line` is called for each complete line (without its '\n') until it returns
  // false. False when a line is too long or `line` stopped.
  template <typename F>
  bool Feed(std::string_view chunk, F&& line) {
    while (!chunk.empty()) {
      const auto nl = chunk.find('\n');
      if (nl == std::string_view::npos) {
        partial_.append(chunk);
        return partial_.size() <= max_;
      }
      bool go;
      if (partial_.empty()) {
        go = line(chunk.substr(0, nl));
      } else {
        partial_.append(chunk.substr(0, nl));
        go = line(std::string_view(partial_));
        partial_.clear();
      }
      if (!go) return false;
      chunk.remove_prefix(nl + 1);
    }
    return true;
  }
  // The last line, when the stream did not end with '\n'.
  const std::string& rest() const { return partial_; }

 private:
  std::size_t max_;
  std::string partial_;
};

// The state of one import while its body streams in.
class Importer {
 public:
  Importer(Service* service, const Limits& limits, bool csv, bool strict,
           std::optional<std::string> robot_scope)
      : limits_(limits),
        csv_(csv),
        strict_(strict),
        robot_scope_(std::move(robot_scope)),
        session_(service->BeginImport()) {}

  // One line of the body; false stops the stream.
  bool Line(std::string_view l) {
    ++line_no_;
    // A UTF-8 byte order mark opens the CSV files Excel writes: not part of the first line.
    if (line_no_ == 1 && l.starts_with("\xEF\xBB\xBF")) l.remove_prefix(3);
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    if (l.empty()) return true;
    if (csv_ && !layout_) {
      CsvLayout parsed;
      if (auto why = CsvLayout::Parse(l, &parsed)) {
        fatal_ = BadRequest("line 1: " + *why, {{"/line/1", *why}});
        return false;
      }
      layout_ = parsed;
      return true;
    }
    ++answer_.rows;
    ImportRow row;
    if (csv_) {
      std::string field, reason;
      if (!layout_->Row(l, &row, &field, &reason))
        return Reject(std::move(field), std::move(reason));
    } else if (auto e = wire::ParseImportLine(l, limits_, &row)) {
      return Reject(e->pointer, e->message);
    }
    if (robot_scope_ && row.robot != *robot_scope_) {
      fatal_ = MakeProblem(http_errors::kForbidden,
                           "line " + std::to_string(line_no_) + ": a robot:" + *robot_scope_ +
                               " token may not import rows of robot " + row.robot,
                           {{"/line/" + std::to_string(line_no_) + "/robot", "is another robot"}});
      return false;
    }
    if (strict_ && answer_.rejected_count > 0) return true;  // nothing will be stored
    store_error_ = session_->Add(row);
    return store_error_.ok();
  }
  void LineTooLong() {
    fatal_ = BadRequest("line " + std::to_string(line_no_ + 1) + " is longer than " +
                        std::to_string(limits_.max_import_line / 1024) + " KiB");
  }
  // After the body: fills the reply with the answer, or the problem.
  void ReplyAfterBody(bool read_to_end, const std::string& rest, Reply& r) {
    if (read_to_end && !rest.empty()) (void)Line(rest);
    if (!fatal_ && store_error_.ok() && csv_ && !layout_)
      fatal_ = BadRequest("the file is empty: it needs a header line");
    if (fatal_) return r.Problem(*fatal_);
    if (!store_error_.ok()) return r.Error(store_error_);
    // A body cut short (the client left, or sent less than its Content-Length) stores nothing.
    if (!read_to_end) return r.Problem(BadRequest("the body ended before it was complete"));
    if (strict_ && answer_.rejected_count > 0) return r.Problem(StrictRefusal());
    StatusOr<ImportResult> done = session_->Finish();
    if (!done.ok()) return r.Error(done.status());
    answer_.stored = *done;
    r.body = wire::EncodeImport(answer_);
  }
  wire::ImportAnswer& answer() { return answer_; }

 private:
  bool Reject(std::string field, std::string reason) {
    ++answer_.rejected_count;
    if (answer_.rejected.size() < limits_.max_listed_rejections)
      answer_.rejected.push_back({line_no_, std::move(field), std::move(reason)});
    return true;
  }
  Problem StrictRefusal() const {
    std::vector<FieldError> errors;
    for (const auto& x : answer_.rejected) {
      if (errors.size() >= limits_.max_problem_errors) break;
      errors.push_back({"/line/" + std::to_string(x.line) +
                            (x.field.empty() ? "" : (x.field[0] == '/' ? x.field : "/" + x.field)),
                        x.reason});
    }
    return BadRequest(std::to_string(answer_.rejected_count) +
                          " rows are invalid; nothing was imported (mode=strict)",
                      std::move(errors));
  }

  const Limits& limits_;
  const bool csv_, strict_;
  const std::optional<std::string> robot_scope_;
  std::unique_ptr<ImportSession> session_;
  std::optional<CsvLayout> layout_;
  std::optional<Problem> fatal_;
  Status store_error_;
  std::int64_t line_no_ = 0;
  wire::ImportAnswer answer_;
};

}  // namespace

void Handlers::Import(Request& q, Reply& r) {
  r.close = true;  // until the body has been read to its end
  QueryParams p(*q.query);
  const auto mode = p.Enum("mode", {"strict", "skip"}, "strict");
  if (auto problem = p.Problems()) return r.Problem(*problem);
  const bool csv = q.media_type == "text/csv";
  if (!csv && q.media_type != "application/x-ndjson") {
    return r.Problem(MakeProblem(
        http_errors::kUnsupportedMediaType, "an import is text/csv or application/x-ndjson",
        {{"/headers/content-type", "must be text/csv or application/x-ndjson"}}));
  }
  if (!q.read_body) return r.Problem(BadRequest("an import needs a body"));
  Importer importer(service_, limits_, csv, *mode == "strict", q.robot_scope);
  importer.answer().mode = *mode;
  LineSplitter lines(limits_.max_import_line);
  bool too_long = false;
  const bool read_to_end = q.read_body([&](const char* data, std::size_t n) {
    if (lines.Feed({data, n}, [&](std::string_view l) { return importer.Line(l); })) return true;
    too_long = lines.rest().size() > limits_.max_import_line;
    return false;
  });
  if (too_long) importer.LineTooLong();
  r.close = !read_to_end;
  importer.ReplyAfterBody(read_to_end, lines.rest(), r);
}

}  // namespace a3p::server
