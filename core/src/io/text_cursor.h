#pragma once
// A forward-only cursor over text held in memory, used by every ascii reader.
// Numbers go through std::from_chars (locale-free, no allocation, correctly
// rounded): that is what makes a million-point ascii scan load in well under
// a second. Line numbers are kept for error messages.

#include <charconv>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <system_error>

namespace r3pm::io {

class TextCursor {
 public:
  // `commas_separate`: treat ',' and ';' like blanks (CSV-style text clouds).
  explicit TextCursor(std::string_view text, std::size_t first_line = 1,
                      bool commas_separate = false)
      : p_(text.data()),
        end_(text.data() + text.size()),
        line_(first_line),
        commas_(commas_separate) {}

  bool AtEnd() const { return p_ == end_; }
  std::size_t line() const { return line_; }
  const char* position() const { return p_; }

  // Skips blanks on the current line (not the newline).
  void SkipBlanks() {
    while (p_ != end_ && IsBlank(*p_)) ++p_;
  }
  // Skips blanks and newlines, counting lines.
  void SkipWhitespace() {
    while (p_ != end_ && (IsBlank(*p_) || *p_ == '\n')) {
      if (*p_ == '\n') ++line_;
      ++p_;
    }
  }
  // True at a newline, at a '#' comment, or at the end (after SkipBlanks).
  bool AtLineEnd() const { return p_ == end_ || *p_ == '\n' || *p_ == '#'; }
  // Moves past the next newline.
  void SkipLine() {
    while (p_ != end_ && *p_ != '\n') ++p_;
    if (p_ != end_) {
      ++p_;
      ++line_;
    }
  }
  // The rest of the current line without its newline (and without a trailing '\r').
  std::string_view RestOfLine() const {
    const char* q = p_;
    while (q != end_ && *q != '\n') ++q;
    std::string_view rest(p_, static_cast<std::size_t>(q - p_));
    if (!rest.empty() && rest.back() == '\r') rest.remove_suffix(1);
    return rest;
  }
  // The next run of non-blank characters on this line (empty at line end); no skipping before.
  std::string_view Token() {
    const char* start = p_;
    while (p_ != end_ && !IsBlank(*p_) && *p_ != '\n') ++p_;
    return {start, static_cast<std::size_t>(p_ - start)};
  }
  // Parses a number at the cursor; it must end at a blank, a newline or the end.
  // On failure the cursor does not move.
  template <class T>
  bool Parse(T& value) {
    const char* start = p_;
    if (start != end_ && *start == '+') ++start;  // from_chars rejects a leading '+'
    const auto [next, ec] = std::from_chars(start, end_, value);
    if (ec != std::errc() || (next != end_ && !IsBlank(*next) && *next != '\n')) return false;
    p_ = next;
    return true;
  }

 private:
  bool IsBlank(char c) const {
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f' ||
           (commas_ && (c == ',' || c == ';'));
  }

  const char* p_;
  const char* end_;
  std::size_t line_;
  bool commas_;
};

// Shown in messages instead of a whole (possibly binary) token.
inline std::string_view Excerpt(std::string_view token) {
  return token.substr(0, 32);
}

}  // namespace r3pm::io
