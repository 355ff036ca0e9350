// SPDX-License-Identifier: Apache-2.0
// plumb::Result<T, E>: a value or a typed error, without exceptions (std::expected-like).
//
// <expected> is C++23 and absent from clang 14's libstdc++ mode, so this is a small
// std::variant-based equivalent. Accessing the wrong alternative is a programming error
// and aborts (it never throws), so the type is usable on the poll path.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>

namespace plumb {

// Generic error categories shared by all folders. A folder that needs finer errors
// defines its own enum and uses Result<T, ItsError>; this one covers the common ground.
enum class Errc : std::uint16_t {
  invalid_argument = 1,  // a caller passed a value outside the domain
  parse_error,           // malformed text input (file, line, column in the message)
  degenerate_geometry,   // collinear/coincident points, too few points, too small spacing
  not_estimable,         // the data cannot determine a parameter
  out_of_range,          // a value outside a device's or model's range
  io_error,              // a system call failed (errno in the message)
  timeout,               // a deadline passed
  not_found,             // a named item does not exist
  unsupported,           // valid request this build or device cannot serve
  internal,              // an invariant broke
};

constexpr const char* to_string(Errc e) noexcept {
  switch (e) {
    case Errc::invalid_argument:
      return "invalid_argument";
    case Errc::parse_error:
      return "parse_error";
    case Errc::degenerate_geometry:
      return "degenerate_geometry";
    case Errc::not_estimable:
      return "not_estimable";
    case Errc::out_of_range:
      return "out_of_range";
    case Errc::io_error:
      return "io_error";
    case Errc::timeout:
      return "timeout";
    case Errc::not_found:
      return "not_found";
    case Errc::unsupported:
      return "unsupported";
    case Errc::internal:
      return "internal";
  }
  return "unknown";
}

// An error: a machine-readable code plus a message for people.
template <class Code>
struct BasicError {
  Code code;
  std::string message;
};
using Error = BasicError<Errc>;

// Tag wrapper so that Result<E, E>-like ambiguities cannot arise: errors are built with
// plumb::fail(...) and values are converted implicitly.
template <class E>
struct Unexpected {
  E error;
};

template <class E>
Unexpected<std::decay_t<E>> unexpected(E&& e) {
  return {std::forward<E>(e)};
}

// Shorthand: return plumb::fail(Errc::parse_error, "line 3: ...");
template <class Code>
Unexpected<BasicError<Code>> fail(Code code, std::string message) {
  return {BasicError<Code>{code, std::move(message)}};
}

template <class T, class E = Error>
class [[nodiscard]] Result {
 public:
  using value_type = T;
  using error_type = E;

  Result(const T& v) : data_(std::in_place_index<0>, v) {}        // NOLINT
  Result(T&& v) : data_(std::in_place_index<0>, std::move(v)) {}  // NOLINT
  template <class G>
  Result(Unexpected<G> u) : data_(std::in_place_index<1>, std::move(u.error)) {}  // NOLINT

  [[nodiscard]] bool has_value() const noexcept { return data_.index() == 0; }
  explicit operator bool() const noexcept { return has_value(); }

  T& value() & {
    check(true);
    return *std::get_if<0>(&data_);
  }
  const T& value() const& {
    check(true);
    return *std::get_if<0>(&data_);
  }
  T&& value() && {
    check(true);
    return std::move(*std::get_if<0>(&data_));
  }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

  const E& error() const& {
    check(false);
    return *std::get_if<1>(&data_);
  }
  E&& error() && {
    check(false);
    return std::move(*std::get_if<1>(&data_));
  }

  template <class U>
  T value_or(U&& fallback) const& {
    return has_value() ? value() : static_cast<T>(std::forward<U>(fallback));
  }

 private:
  void check(bool want_value) const noexcept {
    if (has_value() != want_value) std::abort();  // misuse is a bug, not an error path
  }
  std::variant<T, E> data_;
};

// Result<void, E>: success or an error.
template <class E>
class [[nodiscard]] Result<void, E> {
 public:
  using value_type = void;
  using error_type = E;

  Result() = default;
  template <class G>
  Result(Unexpected<G> u) : error_(std::move(u.error)), ok_(false) {}  // NOLINT

  [[nodiscard]] bool has_value() const noexcept { return ok_; }
  explicit operator bool() const noexcept { return ok_; }
  void value() const {
    if (!ok_) std::abort();
  }
  const E& error() const& {
    if (ok_) std::abort();
    return error_;
  }
  E&& error() && {
    if (ok_) std::abort();
    return std::move(error_);
  }

 private:
  E error_{};
  bool ok_ = true;
};

using Status = Result<void, Error>;

}  // namespace plumb
