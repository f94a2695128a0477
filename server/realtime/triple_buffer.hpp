// Latest-value exchange between one producer thread and one consumer thread, wait-free on both
// sides: the producer never blocks the control loop and the loop never waits for the producer.
#pragma once

#include <atomic>
#include <cstdint>

namespace otolith::realtime {

template <typename T>
class TripleBuffer {
 public:
  /// Producer: publishes a new value (overwrites one the consumer has not read yet).
  void write(const T& value) {
    slots_[back_] = value;
    const std::uint8_t previous =
        middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = previous & kIndex;
  }

  /// Consumer: the newest value if one arrived since the last call (returns false otherwise and
  /// leaves `out` untouched).
  bool read(T& out) {
    if ((middle_.load(std::memory_order_acquire) & kFresh) == 0) return false;
    const std::uint8_t previous = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = previous & kIndex;
    out = slots_[front_];
    return true;
  }

 private:
  static constexpr std::uint8_t kIndex = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;
  T slots_[3]{};
  std::uint8_t back_ = 0;                // producer-owned
  std::uint8_t front_ = 1;               // consumer-owned
  std::atomic<std::uint8_t> middle_{2};  // shared, with the fresh flag
};

}  // namespace otolith::realtime
