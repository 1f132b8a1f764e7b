// Errors as values (no exceptions on the target): a minimal std::expected for C++17.
#pragma once

#include <new>
#include <type_traits>
#include <utility>

namespace legcal {

template <typename E>
struct Unexpected {
  E error;
};

template <typename E>
[[nodiscard]] constexpr Unexpected<std::decay_t<E>> make_unexpected(E&& e) {
  return Unexpected<std::decay_t<E>>{std::forward<E>(e)};
}

/// Holds either a value or an error. Accessing the wrong alternative is a programming error: it traps,
/// because there is no exception to throw and returning garbage would hide the bug.
template <typename T, typename E>
class [[nodiscard]] Expected {
 public:
  Expected(const T& value) : has_value_(true) {
    new (&storage_.value) T(value);
  }  // NOLINT(google-explicit-constructor)
  Expected(T&& value) : has_value_(true) { new (&storage_.value) T(std::move(value)); }  // NOLINT
  template <typename G>
  Expected(Unexpected<G> u) : has_value_(false) {  // NOLINT(google-explicit-constructor)
    new (&storage_.error) E(std::move(u.error));
  }
  Expected(const Expected& other) : has_value_(other.has_value_) {
    if (has_value_) {
      new (&storage_.value) T(other.storage_.value);
    } else {
      new (&storage_.error) E(other.storage_.error);
    }
  }
  Expected(Expected&& other) noexcept : has_value_(other.has_value_) {
    if (has_value_) {
      new (&storage_.value) T(std::move(other.storage_.value));
    } else {
      new (&storage_.error) E(std::move(other.storage_.error));
    }
  }
  Expected& operator=(Expected other) noexcept {
    destroy();
    has_value_ = other.has_value_;
    if (has_value_) {
      new (&storage_.value) T(std::move(other.storage_.value));
    } else {
      new (&storage_.error) E(std::move(other.storage_.error));
    }
    return *this;
  }
  ~Expected() { destroy(); }

  [[nodiscard]] bool has_value() const noexcept { return has_value_; }
  explicit operator bool() const noexcept { return has_value_; }

  [[nodiscard]] T& value() & {
    check(has_value_);
    return storage_.value;
  }
  [[nodiscard]] const T& value() const& {
    check(has_value_);
    return storage_.value;
  }
  [[nodiscard]] T&& value() && {
    check(has_value_);
    return std::move(storage_.value);
  }
  [[nodiscard]] const E& error() const& {
    check(!has_value_);
    return storage_.error;
  }

  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  static void check(bool ok) {
    if (!ok) {
      __builtin_trap();
    }
  }
  void destroy() noexcept {
    if (has_value_) {
      storage_.value.~T();
    } else {
      storage_.error.~E();
    }
  }
  union Storage {
    Storage() {}
    ~Storage() {}
    T value;
    E error;
  } storage_;
  bool has_value_;
};

/// Specialisation for operations that return nothing but may fail.
template <typename E>
class [[nodiscard]] Expected<void, E> {
 public:
  Expected() = default;
  template <typename G>
  Expected(Unexpected<G> u) : error_(std::move(u.error)), has_value_(false) {}  // NOLINT
  [[nodiscard]] bool has_value() const noexcept { return has_value_; }
  explicit operator bool() const noexcept { return has_value_; }
  [[nodiscard]] const E& error() const& {
    if (has_value_) {
      __builtin_trap();
    }
    return error_;
  }

 private:
  E error_{};
  bool has_value_ = true;
};

}  // namespace legcal
