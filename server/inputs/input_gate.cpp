#include "server/inputs/input_gate.hpp"

#include "controllers/core/vehicle_sample_check.hpp"

namespace otolith::server {

const char* gate_verdict_name(GateVerdict verdict) {
  switch (verdict) {
    case GateVerdict::kAccepted:
      return "accepted";
    case GateVerdict::kImplausible:
      return "rejected";
    case GateVerdict::kForeignPublisher:
      return "foreign_publisher";
    case GateVerdict::kStaleSequence:
      return "stale_sequence";
    case GateVerdict::kStaleStamp:
      return "stale_stamp";
    case GateVerdict::kSequenceJump:
      return "sequence_jump";
  }
  return "unknown";
}

bool InputGate::within(std::uint64_t sequence, std::int64_t stamp, std::uint64_t after_sequence,
                       std::int64_t after_stamp) const {
  // Differences, never sums: no overflow whatever the publisher sends; wrap-around is ahead.
  if (!sequence_ahead(sequence, after_sequence) || sequence - after_sequence > settings_.sequence_window) return false;
  if (stamp <= after_stamp) return false;
  const auto step = static_cast<std::uint64_t>(stamp) - static_cast<std::uint64_t>(after_stamp);
  return step <= static_cast<std::uint64_t>(settings_.stamp_window_ns);
}

void InputGate::note_foreign(Publication publication, std::int64_t now_ns, bool competing) {
  last_foreign_ = publication;
  last_foreign_ns_ = now_ns;
  Foreign* slot = nullptr;
  for (auto& f : foreign_)
    if (f.used && f.publication == publication) slot = &f;
  if (slot == nullptr) {  // a free slot, else the one heard longest ago
    for (auto& f : foreign_)
      if (slot == nullptr || !f.used || (slot->used && f.heard_ns < slot->heard_ns)) slot = &f;
    slot->competed = false;
  }
  slot->publication = publication;
  slot->heard_ns = now_ns;
  slot->used = true;
  slot->competed = slot->competed || competing;
}

bool InputGate::competed(Publication publication) const {
  for (const auto& f : foreign_)
    if (f.used && f.publication == publication && f.competed) return true;
  return false;
}

bool InputGate::may_take_over(Publication publication, std::int64_t now_ns, const GateContext& context,
                              bool& by_operator) const {
  by_operator = false;
  if (!following_) return true;  // the first publisher heard
  const bool live = followed_live(now_ns);
  if (context.chosen != 0 && context.chosen == publication && (context.parked || !live)) {
    by_operator = true;
    return true;
  }
  if (live) return false;
  switch (settings_.takeover) {
    case TakeoverPolicy::kAfterSilence:
      return true;
    case TakeoverPolicy::kWhenParked:
      return context.parked && !competed(publication);
    case TakeoverPolicy::kOperator:
      return false;
  }
  return false;
}

int InputGate::live_foreign_publishers(std::int64_t now_ns) const {
  int n = 0;
  for (const auto& f : foreign_)
    if (f.used && f.publication != followed_ && now_ns - f.heard_ns <= settings_.publisher_timeout_ns) ++n;
  return n;
}

GateVerdict InputGate::check(const VehicleMessage& message, Publication publication, std::int64_t now_ns,
                             const GateContext& context) {
  if (!following_ || publication != followed_) {
    bool by_operator = false;
    if (!may_take_over(publication, now_ns, context, by_operator)) {
      note_foreign(publication, now_ns, followed_live(now_ns));
      return GateVerdict::kForeignPublisher;
    }
    // Follow this one, from scratch; it is no longer foreign.
    previous_ = following_ ? followed_ : 0;
    by_operator_ = by_operator;
    following_ = true;
    followed_ = publication;
    ++takeovers_;
    have_accepted_ = false;
    have_candidate_ = false;
    for (auto& f : foreign_)
      if (f.publication == publication) f = Foreign{};
  }
  followed_heard_ns_ = now_ns;

  if (implausibility(message.sample) != nullptr) return GateVerdict::kImplausible;

  const std::uint64_t sequence = message.sequence_number;
  const std::int64_t stamp = message.stamp_ns;
  if (have_accepted_) {
    if (!sequence_ahead(sequence, last_sequence_)) return GateVerdict::kStaleSequence;
    if (stamp <= last_stamp_) return GateVerdict::kStaleStamp;
  }
  // The first sample of a publisher, or a jump: accepted only when the next sample continues from
  // it (a corrupted first sequence number must not become the reference for all that follow).
  if (!have_accepted_ || !within(sequence, stamp, last_sequence_, last_stamp_)) {
    const bool confirms = have_candidate_ && within(sequence, stamp, candidate_sequence_, candidate_stamp_);
    if (!confirms) {
      have_candidate_ = true;
      candidate_sequence_ = sequence;
      candidate_stamp_ = stamp;
      return GateVerdict::kSequenceJump;
    }
  }
  have_accepted_ = true;
  have_candidate_ = false;
  last_sequence_ = sequence;
  last_stamp_ = stamp;
  return GateVerdict::kAccepted;
}

}  // namespace otolith::server
