// The input gate: which VehicleState samples reach the control loop. Runs on the DDS listener
// thread for every sample, so it is a small pure class: no allocation, no locks, no clock of its
// own (the caller passes `now_ns`), and a verdict with a reason for every sample.
//
// One vehicle, followed: the first publisher (writer GUID) heard is followed; a sample from another
// publisher while the followed one was heard within the input timeout is ignored and counted as
// foreign. Once the followed publisher has been silent for the timeout, the next publisher heard is
// followed (a restarted publisher has a new writer GUID, so it is a new publisher).
//
// Order within the followed publisher: a sample is accepted when its sequence number is in
// (last, last + sequence_window] and its stamp in (last, last + stamp_window]. An older or equal
// sequence number or stamp (a duplicate, a replay) is always refused. A sample jumping further
// ahead is refused and kept as a candidate; only the next sample continuing from the candidate
// (sequence in (candidate, candidate + window], stamp after it) accepts the jump. So one corrupted
// sequence number or stamp costs that sample and nothing else; a real gap costs one sample. The
// first sample of a newly followed publisher is such a candidate too (it has nothing to be checked
// against), so a publisher's stream starts with its second sample.
#pragma once

#include <array>
#include <cstdint>

#include "server/dds/messages.hpp"

namespace otolith::server {

enum class GateVerdict : std::uint8_t {
  kAccepted,
  kImplausible,       ///< non-finite or outside the plausibility bounds
  kForeignPublisher,  ///< another publisher than the followed one, which is live
  kStaleSequence,     ///< sequence number not above the last accepted one (duplicate, replay)
  kStaleStamp,        ///< stamp_ns not after the last accepted one
  kSequenceJump,      ///< too far ahead, or the first of a publisher: a candidate until the next confirms it
};
const char* gate_verdict_name(GateVerdict verdict);

struct InputGateSettings {
  std::int64_t publisher_timeout_ns = 100'000'000;  ///< loop.input_timeout: silence before a takeover
  std::uint64_t sequence_window = 100;              ///< largest accepted step of the sequence number
  std::int64_t stamp_window_ns = 1'000'000'000;     ///< largest accepted step of stamp_ns
};

class InputGate {
 public:
  using Publication = std::uint64_t;
  static constexpr std::size_t kTrackedForeign = 8;

  explicit InputGate(InputGateSettings settings = {}) : settings_(settings) {}

  /// The verdict on one sample, updating the gate's state. Wait-free, allocation-free.
  GateVerdict check(const VehicleMessage& message, Publication publication, std::int64_t now_ns);

  const InputGateSettings& settings() const { return settings_; }
  bool following() const { return following_; }
  Publication followed() const { return followed_; }
  /// Number of times the followed publisher changed (the first one included).
  std::uint64_t takeovers() const { return takeovers_; }
  /// Distinct foreign publishers heard within the timeout before `now_ns` (at most kTrackedForeign).
  int live_foreign_publishers(std::int64_t now_ns) const;
  Publication last_foreign() const { return last_foreign_; }
  std::int64_t last_foreign_ns() const { return last_foreign_ns_; }

 private:
  struct Foreign {
    Publication publication = 0;
    std::int64_t heard_ns = 0;
    bool used = false;
  };
  void note_foreign(Publication publication, std::int64_t now_ns);
  bool within(std::uint64_t sequence, std::int64_t stamp, std::uint64_t after_sequence, std::int64_t after_stamp) const;

  InputGateSettings settings_;
  bool following_ = false;
  Publication followed_ = 0;
  std::int64_t followed_heard_ns_ = 0;
  std::uint64_t takeovers_ = 0;
  bool have_accepted_ = false;
  std::uint64_t last_sequence_ = 0;
  std::int64_t last_stamp_ = 0;
  bool have_candidate_ = false;
  std::uint64_t candidate_sequence_ = 0;
  std::int64_t candidate_stamp_ = 0;
  std::array<Foreign, kTrackedForeign> foreign_{};
  Publication last_foreign_ = 0;
  std::int64_t last_foreign_ns_ = 0;
};

}  // namespace otolith::server
