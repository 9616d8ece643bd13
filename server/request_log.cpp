#include "server/request_log.h"

#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string_view>

namespace r3pm::server {

namespace {

constexpr const char* kRequestLogger = "request";
// Field order is kept so that lines read the same way every time.
using Json = nlohmann::ordered_json;

// Request lines travel through spdlog as a JSON object of fields; each format
// renders them its own way, so the call site does not need to know the format.
Json ParseFields(const spdlog::details::log_msg& msg) {
  return Json::parse(msg.payload.begin(), msg.payload.end(), nullptr, false);
}

bool IsRequestLine(const spdlog::details::log_msg& msg) {
  return std::string_view(msg.logger_name.data(), msg.logger_name.size()) == kRequestLogger;
}

std::string Dump(const Json& json) {
  return json.dump(-1, ' ', false, Json::error_handler_t::replace);
}

// One JSON object per line: ordinary messages become "msg"; request fields are
// merged into the line so that a log pipeline can filter on request_id or status.
class JsonLineFormatter final : public spdlog::formatter {
 public:
  void format(const spdlog::details::log_msg& msg, spdlog::memory_buf_t& dest) override {
    Json line;
    const auto micros =
        std::chrono::duration_cast<std::chrono::microseconds>(msg.time.time_since_epoch()).count();
    line["ts"] = static_cast<double>(micros) / 1e6;
    const auto level = spdlog::level::to_string_view(msg.level);
    line["level"] = std::string(level.data(), level.size());
    if (IsRequestLine(msg)) {
      line["logger"] = kRequestLogger;
      line.update(ParseFields(msg));
    } else {
      line["msg"] = std::string(msg.payload.data(), msg.payload.size());
    }
    const std::string text = Dump(line) + "\n";
    dest.append(text.data(), text.data() + text.size());
  }
  std::unique_ptr<spdlog::formatter> clone() const override {
    return std::make_unique<JsonLineFormatter>();
  }
};

// Plain text: "<time> <level> <message>"; request fields as key=value pairs.
class TextLineFormatter final : public spdlog::formatter {
 public:
  TextLineFormatter() : pattern_("%Y-%m-%dT%H:%M:%S.%e %l %v") {}
  void format(const spdlog::details::log_msg& msg, spdlog::memory_buf_t& dest) override {
    if (!IsRequestLine(msg)) {
      const std::string_view payload(msg.payload.data(), msg.payload.size());
      if (!HasControl(payload)) {
        pattern_.format(msg, dest);
        return;
      }
      // A message may quote a client's text: one log line stays one line.
      const std::string escaped = EscapeControl(payload);
      spdlog::details::log_msg rendered = msg;
      rendered.payload = escaped;
      pattern_.format(rendered, dest);
      return;
    }
    std::string text = "request";
    const Json fields = ParseFields(msg);
    for (const auto& [key, value] : fields.items()) {
      text +=
          " " + key + "=" + (value.is_string() ? Quoted(value.get<std::string>()) : Dump(value));
    }
    spdlog::details::log_msg rendered = msg;
    rendered.payload = text;
    pattern_.format(rendered, dest);
  }
  std::unique_ptr<spdlog::formatter> clone() const override {
    return std::make_unique<TextLineFormatter>();
  }

 private:
  // JSON string syntax escapes quotes and control characters, so a client's
  // cad_id or request_id cannot end the line or forge a field.
  static std::string Quoted(const std::string& value) {
    if (!value.empty() && value.find_first_of(" \"=") == std::string::npos && !HasControl(value))
      return value;
    return Dump(value);
  }
  static bool HasControl(std::string_view text) {
    return std::any_of(text.begin(), text.end(),
                       [](unsigned char c) { return c < 0x20 || c == 0x7f; });
  }
  static std::string EscapeControl(std::string_view text) {
    std::string out;
    out.reserve(text.size());
    for (const unsigned char c : text) {
      if (c >= 0x20 && c != 0x7f) {
        out += static_cast<char>(c);
        continue;
      }
      char code[8];
      std::snprintf(code, sizeof code, "\\x%02x", c);
      out += code;
    }
    return out;
  }
  spdlog::pattern_formatter pattern_;
};

}  // namespace

void ConfigureLogging(LogFormat format, const std::string& level) {
  auto sink = std::make_shared<spdlog::sinks::stdout_sink_mt>();
  if (format == LogFormat::kJson) {
    sink->set_formatter(std::make_unique<JsonLineFormatter>());
  } else {
    sink->set_formatter(std::make_unique<TextLineFormatter>());
  }
  auto main_logger = std::make_shared<spdlog::logger>("", sink);
  auto request_logger = std::make_shared<spdlog::logger>(kRequestLogger, sink);
  for (const auto& logger : {main_logger, request_logger}) {
    logger->set_level(spdlog::level::from_str(level));
    logger->flush_on(spdlog::level::info);
  }
  spdlog::set_default_logger(main_logger);
  spdlog::drop(kRequestLogger);
  spdlog::register_logger(request_logger);
}

void LogRequest(const RequestLogLine& line) {
  auto logger = spdlog::get(kRequestLogger);
  if (!logger) logger = spdlog::default_logger();  // logging not configured: raw fields
  const bool ok = std::string_view(line.status) == "OK";
  const auto level = ok ? spdlog::level::info : spdlog::level::warn;
  if (!logger || !logger->should_log(level)) return;
  Json fields = {{"method", line.method}, {"request_id", line.request_id},
                 {"cad_id", line.cad_id}, {"points", line.points},
                 {"status", line.status}, {"latency_ms", line.latency_ms}};
  if (line.fitness >= 0) fields["fitness"] = line.fitness;
  if (!line.verdict.empty()) {
    fields["verdict"] = line.verdict;
    fields["verdict_score"] = line.verdict_score;
    fields["winner"] = line.winner;
  }
  if (!line.peer.empty()) fields["peer"] = line.peer;
  if (!line.message.empty()) fields["error"] = line.message;
  if (line.suppressed > 0) fields["similar_lines_left_out"] = line.suppressed;
  logger->log(level, "{}", Dump(fields));
}

}  // namespace r3pm::server
