// The input gate: which VehicleState samples reach the control loop. Runs on the DDS listener
// thread for every sample, so it is a small pure class: no allocation, no locks, no clock of its
// own (the caller passes `now_ns`), and a verdict with a reason for every sample.
//
// One vehicle, followed: the first publisher (writer GUID) heard is followed; a sample from another
// publisher is ignored and counted as foreign. Another publisher replaces the followed one only
// (a restarted publisher has a new writer GUID, so it is a new publisher):
//  - when the operator chose it (GateContext::chosen), while the platform is parked or the followed
//    publisher silent; or
//  - by the takeover policy (dds.publisher_takeover), once the followed one has been silent for the
//    input timeout: kWhenParked (the default) only while the platform is parked, and never a
//    publisher that competed — one heard while the followed one was live (a forgotten demo
//    simulator must not take over after a hiccup of the real one); kAfterSilence any publisher
//    (the behaviour before issue 26); kOperator never.
// A competing publisher is remembered in the table of foreign publishers (kTrackedForeign of them;
// with more, the one heard longest ago is forgotten).
//
// Order within the followed publisher: sequence numbers are compared with wrap-around (serial
// number) arithmetic, so the stream goes on past 2^64 - 1 → 0: a sequence number is ahead of
// `last` when (sequence − last) mod 2^64 is in [1, 2^63), behind otherwise. A sample is accepted
// when its sequence number is 1..sequence_window ahead of the last and its stamp in (last,
// last + stamp_window]. An older or equal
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

/// When another publisher may replace the followed one by itself (see above).
enum class TakeoverPolicy : std::uint8_t { kWhenParked, kOperator, kAfterSilence };

struct InputGateSettings {
  std::int64_t publisher_timeout_ns = 100'000'000;  ///< loop.input_timeout: silence before a takeover
  std::uint64_t sequence_window = 100;              ///< largest accepted step of the sequence number
  std::int64_t stamp_window_ns = 1'000'000'000;     ///< largest accepted step of stamp_ns
  TakeoverPolicy takeover = TakeoverPolicy::kWhenParked;
};

/// What the caller knows and the gate does not.
struct GateContext {
  bool parked = false;       ///< no algorithm drives the platform (PARKED, FAULT)
  std::uint64_t chosen = 0;  ///< the publication the operator chose to follow; 0 = none
};

/// True when `sequence` is ahead of `reference` in wrap-around arithmetic (1 ≤ difference < 2^63).
constexpr bool sequence_ahead(std::uint64_t sequence, std::uint64_t reference) {
  const std::uint64_t d = sequence - reference;
  return d != 0 && d < (std::uint64_t{1} << 63);
}

class InputGate {
 public:
  using Publication = std::uint64_t;
  static constexpr std::size_t kTrackedForeign = 8;

  explicit InputGate(InputGateSettings settings = {}) : settings_(settings) {}

  /// The verdict on one sample, updating the gate's state. Wait-free, allocation-free.
  GateVerdict check(const VehicleMessage& message, Publication publication, std::int64_t now_ns,
                    const GateContext& context = {});

  const InputGateSettings& settings() const { return settings_; }
  bool following() const { return following_; }
  Publication followed() const { return followed_; }
  /// Number of times the followed publisher changed (the first one included).
  std::uint64_t takeovers() const { return takeovers_; }
  /// The last change: the publisher followed before it (0 for the first), and whether the
  /// operator chose it (else the policy did, or it was the first).
  Publication previous() const { return previous_; }
  bool taken_by_operator() const { return by_operator_; }
  /// The followed publisher has been heard within the input timeout before `now_ns`.
  bool followed_live(std::int64_t now_ns) const {
    return following_ && now_ns - followed_heard_ns_ <= settings_.publisher_timeout_ns;
  }
  /// Distinct foreign publishers heard within the timeout before `now_ns` (at most kTrackedForeign).
  int live_foreign_publishers(std::int64_t now_ns) const;
  Publication last_foreign() const { return last_foreign_; }
  std::int64_t last_foreign_ns() const { return last_foreign_ns_; }

 private:
  struct Foreign {
    Publication publication = 0;
    std::int64_t heard_ns = 0;
    bool used = false;
    bool competed = false;  ///< heard while the followed publisher was live
  };
  void note_foreign(Publication publication, std::int64_t now_ns, bool competing);
  bool competed(Publication publication) const;
  bool may_take_over(Publication publication, std::int64_t now_ns, const GateContext& context, bool& by_operator) const;
  bool within(std::uint64_t sequence, std::int64_t stamp, std::uint64_t after_sequence, std::int64_t after_stamp) const;

  InputGateSettings settings_;
  bool following_ = false;
  Publication followed_ = 0;
  std::int64_t followed_heard_ns_ = 0;
  std::uint64_t takeovers_ = 0;
  Publication previous_ = 0;
  bool by_operator_ = false;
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
