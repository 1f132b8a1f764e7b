// A read-only, random-access view of a window of KinFrames, whatever holds them: a plain array on the host, the
// hub's packed fixed-point window (calib/window.hpp) on the target. Elements are returned by value, so a view over
// packed storage decodes on access and the solver never needs the window in float. Type-erased (a function
// pointer, not a template parameter) so the calibration templates are instantiated once per scalar type.
#pragma once

#include <cstddef>
#include <iterator>

#include "legcal/types.hpp"
#include "legcal/util/span.hpp"

namespace legcal {

template <typename S>
class FrameView {
 public:
  /// Decodes frame i of the storage at context. Must not fail: the view's owner guarantees i < size.
  using Getter = KinFrame<S> (*)(const void* context, std::size_t i) noexcept;

  class Iterator {
   public:
    using iterator_category = std::forward_iterator_tag;
    using value_type = KinFrame<S>;
    using difference_type = std::ptrdiff_t;
    using pointer = void;
    using reference = KinFrame<S>;

    Iterator(const FrameView* view, std::size_t i) noexcept : view_(view), i_(i) {}
    [[nodiscard]] KinFrame<S> operator*() const noexcept { return (*view_)[i_]; }
    Iterator& operator++() noexcept {
      ++i_;
      return *this;
    }
    [[nodiscard]] bool operator==(const Iterator& o) const noexcept { return i_ == o.i_; }
    [[nodiscard]] bool operator!=(const Iterator& o) const noexcept { return i_ != o.i_; }

   private:
    const FrameView* view_;
    std::size_t i_;
  };

  constexpr FrameView() noexcept = default;
  /// A view of contiguous frames (the host's vectors, test arrays).
  FrameView(Span<const KinFrame<S>> frames) noexcept  // NOLINT(google-explicit-constructor)
      : context_(frames.data()), size_(frames.size()), get_(&get_contiguous) {}
  FrameView(const void* context, std::size_t size, Getter get) noexcept : context_(context), size_(size), get_(get) {}

  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  [[nodiscard]] KinFrame<S> operator[](std::size_t i) const noexcept { return get_(context_, i); }
  [[nodiscard]] Iterator begin() const noexcept { return Iterator(this, 0); }
  [[nodiscard]] Iterator end() const noexcept { return Iterator(this, size_); }

 private:
  static KinFrame<S> get_contiguous(const void* context, std::size_t i) noexcept {
    return static_cast<const KinFrame<S>*>(context)[i];
  }

  const void* context_ = nullptr;
  std::size_t size_ = 0;
  Getter get_ = &get_contiguous;
};

}  // namespace legcal
