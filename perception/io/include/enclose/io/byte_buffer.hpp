#pragma once
/// @file
/// A byte vector whose resize leaves new bytes uninitialised: the bag readers' chunk
/// buffers are filled by a decompressor or a read right after they grow, and zeroing a
/// megabyte first cost a third of an lz4 chunk's decompression.
#include <cstdint>
#include <memory>
#include <vector>

namespace enclose::io {

template <typename T>
struct DefaultInitAllocator : std::allocator<T> {
  template <typename U>
  struct rebind {
    using other = DefaultInitAllocator<U>;
  };
  using std::allocator<T>::allocator;
  template <typename U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;  // default-, not value-initialised: no zeroing
  }
  template <typename U, typename... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

using ByteBuffer = std::vector<std::uint8_t, DefaultInitAllocator<std::uint8_t>>;

}  // namespace enclose::io
