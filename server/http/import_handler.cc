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
           std::optional<std::string> robot_scope, std::string source, CsvLayout::Mapping columns)
      : limits_(limits),
        csv_(csv),
        strict_(strict),
        robot_scope_(std::move(robot_scope)),
        columns_(std::move(columns)),
        session_(service->BeginImport(std::move(source))) {}

  // One line of the body; false stops the stream.
  bool Line(std::string_view l) {
    ++line_no_;
    // A UTF-8 byte order mark opens the CSV files Excel writes: not part of the first line.
    if (line_no_ == 1 && l.starts_with("\xEF\xBB\xBF")) l.remove_prefix(3);
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    if (l.empty()) return true;
    if (csv_ && !layout_) {
      CsvLayout parsed;
      if (auto why = CsvLayout::Parse(l, columns_, &parsed)) {
        const std::string at = "/line/" + std::to_string(line_no_);
        fatal_ = BadRequest("line " + std::to_string(line_no_) + ": " + *why, {{at, *why}});
        return false;
      }
      layout_ = parsed;
      answer_.ignored_columns = layout_->ignored();
      return true;
    }
    ++answer_.rows;
    ImportRow row;
    row.line = line_no_;
    bool identified = false;
    std::string field, reason;
    if (csv_) {
      if (!layout_->Row(l, &row, &field, &reason, &identified)) {
        return RejectRow(row, identified, std::move(field), std::move(reason));
      }
    } else if (auto e = wire::ParseImportLine(l, limits_, &row, &identified)) {
      return RejectRow(row, identified, e->pointer, e->message);
    }
    row.line = line_no_;
    if (robot_scope_ && row.robot != *robot_scope_) {
      fatal_ = MakeProblem(http_errors::kForbidden,
                           "line " + std::to_string(line_no_) + ": a robot:" + *robot_scope_ +
                               " token may not import rows of robot " + row.robot,
                           {{"/line/" + std::to_string(line_no_) + "/robot", "is another robot"}});
      return false;
    }
    if (strict_ && answer_.rejected_count > 0) return true;  // nothing will be stored
    StatusOr<std::optional<ImportChecks::Refusal>> added = session_->Add(std::move(row));
    if (!added.ok()) {
      store_error_ = added.status();
      return false;
    }
    if (*added) return Reject((*added)->field, (*added)->reason);
    return true;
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
  // A row the parser refused: its episode is refused with it when the row says whose it is.
  bool RejectRow(const ImportRow& row, bool identified, std::string field, std::string reason) {
    if (identified) {
      session_->Rejected(row);
    } else {
      session_->Unreadable();
    }
    return Reject(std::move(field), std::move(reason));
  }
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
  const CsvLayout::Mapping columns_;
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
  // What rows without a report id are keyed by: a re-import of the same source counts each once.
  std::string source;
  if (const std::string* s = p.Raw("source")) {
    if (s->empty() || s->size() > 1024) {
      p.Error("source", "must be 1-1024 characters (a path or a name of the log)");
    } else {
      source = *s;
    }
  }
  CsvLayout::Mapping columns;
  if (const std::string* c = p.Raw("columns")) {
    if (auto why = CsvLayout::ParseMapping(*c, &columns)) p.Error("columns", *why);
  }
  if (auto problem = p.Problems()) return r.Problem(*problem);
  const bool csv = q.media_type == "text/csv";
  if (!csv && q.media_type != "application/x-ndjson") {
    return r.Problem(MakeProblem(
        http_errors::kUnsupportedMediaType, "an import is text/csv or application/x-ndjson",
        {{"/headers/content-type", "must be text/csv or application/x-ndjson"}}));
  }
  if (!q.read_body) return r.Problem(BadRequest("an import needs a body"));
  Importer importer(service_, limits_, csv, *mode == "strict", q.robot_scope, std::move(source),
                    std::move(columns));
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
