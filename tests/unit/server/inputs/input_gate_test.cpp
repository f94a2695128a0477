// The input gate as a pure function of (message, publication, now): which VehicleState samples the
// control loop may use, and why the others are refused.
#include <gtest/gtest.h>

#include <limits>

#include "server/inputs/input_gate.hpp"
#include "tests/unit/support/allocation_counter.hpp"

using namespace otolith::server;

namespace {
constexpr std::int64_t kMs = 1'000'000;
constexpr InputGate::Publication kA = 0xA, kB = 0xB, kC = 0xC;

VehicleMessage sample(std::uint64_t sequence, std::int64_t stamp_ns) {
  VehicleMessage m;
  m.sequence_number = sequence;
  m.stamp_ns = stamp_ns;
  return m;
}

// A steady publisher: sequence n, stamp n ms, heard at n ms.
struct Stream {
  InputGate::Publication publication;
  std::uint64_t sequence;
  GateVerdict next(InputGate& dut, std::int64_t now_ns) {
    ++sequence;
    return dut.check(sample(sequence, static_cast<std::int64_t>(sequence) * kMs), publication, now_ns);
  }
};

InputGateSettings settings() {
  InputGateSettings s;
  s.publisher_timeout_ns = 100 * kMs;
  s.sequence_window = 100;
  s.stamp_window_ns = 1000 * kMs;
  return s;
}
}  // namespace

TEST(InputGate, AcceptsASteadyStreamAfterItsFirstSample) {
  InputGate dut(settings());
  Stream a{kA, 1000};
  EXPECT_EQ(a.next(dut, 1 * kMs), GateVerdict::kSequenceJump);  // nothing to check the first against
  for (int k = 2; k < 100; ++k) ASSERT_EQ(a.next(dut, k * kMs), GateVerdict::kAccepted) << k;
  EXPECT_TRUE(dut.following());
  EXPECT_EQ(dut.followed(), kA);
}

TEST(InputGate, ACorruptedSequenceNumberCostsOnlyThatSample) {
  InputGate dut(settings());
  Stream a{kA, 0};
  for (int k = 1; k <= 10; ++k) a.next(dut, k * kMs);
  // GIVEN one sample whose sequence number is 900 too high
  EXPECT_EQ(dut.check(sample(a.sequence + 900, 11 * kMs), kA, 11 * kMs), GateVerdict::kSequenceJump);
  // THEN every valid sample after it is accepted
  for (int k = 12; k < 1000; ++k) ASSERT_EQ(a.next(dut, k * kMs), GateVerdict::kAccepted) << k;
  // and so after a corrupted stamp far in the future, or a sequence number at the top of the range
  EXPECT_EQ(dut.check(sample(a.sequence + 1, std::numeric_limits<std::int64_t>::max()), kA, 1000 * kMs),
            GateVerdict::kSequenceJump);
  // (2^64 - 1 is 1001 behind in wrap-around arithmetic: refused as stale)
  EXPECT_EQ(dut.check(sample(std::numeric_limits<std::uint64_t>::max(), 1000 * kMs), kA, 1000 * kMs),
            GateVerdict::kStaleSequence);
  for (int k = 0; k < 50; ++k) ASSERT_EQ(a.next(dut, (1001 + k) * kMs), GateVerdict::kAccepted) << k;
}

TEST(InputGate, AJumpIsAcceptedWhenTheNextSampleContinuesFromIt) {
  InputGate dut(settings());
  Stream a{kA, 0};
  for (int k = 1; k <= 10; ++k) a.next(dut, k * kMs);
  // A real gap of 5000 samples (publisher-side loss): the first after it is held back ...
  a.sequence += 5000;
  EXPECT_EQ(a.next(dut, 11 * kMs), GateVerdict::kSequenceJump);
  // ... and the next one, continuing from it, is accepted, as is all that follows.
  for (int k = 12; k < 30; ++k) ASSERT_EQ(a.next(dut, k * kMs), GateVerdict::kAccepted) << k;
}

TEST(InputGate, ReplaysDuplicatesAndOldStampsAreAlwaysRefused) {
  InputGate dut(settings());
  Stream a{kA, 5000};
  for (int k = 1; k <= 2000; ++k) a.next(dut, k * kMs);
  const std::uint64_t last = a.sequence;
  EXPECT_EQ(dut.check(sample(last, static_cast<std::int64_t>(last) * kMs), kA, 2001 * kMs),
            GateVerdict::kStaleSequence);
  // Far behind (today's "restarted publisher" rule accepted anything 1000 behind): refused too.
  for (std::uint64_t back : {1u, 50u, 999u, 1000u, 1001u, 1500u, 4000u})
    EXPECT_EQ(dut.check(sample(last - back, static_cast<std::int64_t>(last - back) * kMs), kA, 2001 * kMs),
              GateVerdict::kStaleSequence)
        << back;
  EXPECT_EQ(dut.check(sample(0, 0), kA, 2001 * kMs), GateVerdict::kStaleSequence);
  // A newer sequence number with a stamp not after the last accepted one.
  EXPECT_EQ(dut.check(sample(last + 1, static_cast<std::int64_t>(last) * kMs), kA, 2001 * kMs),
            GateVerdict::kStaleStamp);
  EXPECT_EQ(dut.check(sample(last + 1, 0), kA, 2001 * kMs), GateVerdict::kStaleStamp);
  // The stream itself continues.
  EXPECT_EQ(a.next(dut, 2002 * kMs), GateVerdict::kAccepted);
}

TEST(InputGate, AReplayedTailCannotConfirmItselfAsAJump) {
  InputGate dut(settings());
  Stream a{kA, 0};
  for (int k = 1; k <= 3000; ++k) a.next(dut, k * kMs);
  // A replay of samples 1..200 in order: each is older than the last accepted one.
  for (std::uint64_t s = 1; s <= 200; ++s)
    ASSERT_EQ(dut.check(sample(s, static_cast<std::int64_t>(s) * kMs), kA, 3001 * kMs), GateVerdict::kStaleSequence);
}

TEST(InputGate, ASequenceNumberWrappingPast2To64IsFollowedOnAndBehindItIsStale) {
  InputGate dut(settings());
  constexpr std::uint64_t kTop = std::numeric_limits<std::uint64_t>::max();
  Stream a{kA, kTop - 50};
  for (int k = 1; k <= 50; ++k) a.next(dut, k * kMs);
  ASSERT_EQ(a.sequence, kTop);
  // (its stamps ran −50 ms … −1 ms) THEN 0, 1, 2, … continue the stream (today: every one refused
  // as stale, forever)
  for (std::uint64_t s = 0; s < 100; ++s) {
    const auto t = static_cast<std::int64_t>(s);
    ASSERT_EQ(dut.check(sample(s, t * kMs), kA, (51 + t) * kMs), GateVerdict::kAccepted) << s;
  }
  // AND a sample from before the wrap is behind: stale, not a jump
  EXPECT_EQ(dut.check(sample(kTop - 3, 1000 * kMs * 1000), kA, 200 * kMs), GateVerdict::kStaleSequence);
  EXPECT_EQ(dut.check(sample(99, 1000 * kMs * 1000), kA, 201 * kMs), GateVerdict::kStaleSequence);
  // The arithmetic: ahead is 1 ≤ (s − r) mod 2^64 < 2^63
  EXPECT_TRUE(sequence_ahead(0, kTop));
  EXPECT_TRUE(sequence_ahead(5, kTop - 5));
  EXPECT_FALSE(sequence_ahead(kTop, 0));
  EXPECT_FALSE(sequence_ahead(7, 7));
  EXPECT_TRUE(sequence_ahead(std::uint64_t{1} << 62, 0));
  EXPECT_FALSE(sequence_ahead(std::uint64_t{1} << 63, 0));
}

TEST(InputGate, ASecondLivePublisherIsIgnoredUntilTheFollowedOneIsSilent) {
  InputGateSettings after_silence = settings();
  after_silence.takeover = TakeoverPolicy::kAfterSilence;  // the policy before issue 26
  InputGate dut(after_silence);
  Stream a{kA, 0}, b{kB, 70000}, c{kC, 10};
  std::int64_t now = 0;
  for (int k = 0; k < 10; ++k) a.next(dut, now += kMs);
  // WHEN B publishes interleaved with A
  for (int k = 0; k < 200; ++k) {
    ASSERT_EQ(a.next(dut, now += kMs), GateVerdict::kAccepted);
    ASSERT_EQ(b.next(dut, now), GateVerdict::kForeignPublisher);
  }
  c.next(dut, now);
  EXPECT_EQ(dut.followed(), kA);
  EXPECT_EQ(dut.live_foreign_publishers(now), 2);
  EXPECT_EQ(dut.last_foreign(), kC);
  // WHEN A stops: B is still foreign until A has been silent for the timeout ...
  const std::int64_t a_last = now;
  while (now < a_last + 100 * kMs) {
    now += 10 * kMs;
    if (now <= a_last + 100 * kMs) {
      ASSERT_EQ(b.next(dut, now), GateVerdict::kForeignPublisher);
    }
  }
  // ... then B is followed (its first sample a candidate, the second accepted)
  EXPECT_EQ(b.next(dut, now += kMs), GateVerdict::kSequenceJump);
  EXPECT_EQ(dut.followed(), kB);
  EXPECT_EQ(b.next(dut, now += kMs), GateVerdict::kAccepted);
  // and A, back again, is the foreign one now.
  EXPECT_EQ(a.next(dut, now += kMs), GateVerdict::kForeignPublisher);
  EXPECT_EQ(dut.takeovers(), 2u);
  EXPECT_EQ(dut.live_foreign_publishers(now), 1);
  EXPECT_EQ(dut.live_foreign_publishers(now + 200 * kMs), 0);
}

TEST(InputGate, ImplausibleSamplesAreRefusedButKeepThePublisherLive) {
  InputGate dut(settings());
  Stream a{kA, 0}, b{kB, 0};
  std::int64_t now = 0;
  for (int k = 0; k < 5; ++k) a.next(dut, now += kMs);
  VehicleMessage bad = sample(a.sequence + 1, static_cast<std::int64_t>(a.sequence + 1) * kMs);
  bad.sample.specific_force.x() = std::numeric_limits<double>::quiet_NaN();
  for (int k = 0; k < 50; ++k) {
    now += 10 * kMs;
    ASSERT_EQ(dut.check(bad, kA, now), GateVerdict::kImplausible);
    ASSERT_EQ(b.next(dut, now), GateVerdict::kForeignPublisher);
  }
  EXPECT_EQ(dut.followed(), kA);
}

TEST(InputGate, ChecksWithoutAllocating) {
  InputGate dut(settings());
  Stream a{kA, 0}, b{kB, 0};
  otolith::testing::AllocationGuard guard;
  std::int64_t now = 0;
  for (int k = 0; k < 1000; ++k) {
    a.next(dut, now += kMs);
    b.next(dut, now);
    dut.check(sample(a.sequence + 900, now), kA, now);
    (void)dut.live_foreign_publishers(now);
  }
  EXPECT_EQ(guard.count(), 0u);
}

namespace {
// A followed publisher A and a competing one B heard together; then A falls silent.
void compete_then_silence(InputGate& dut, Stream& a, Stream& b, std::int64_t& now) {
  for (int k = 0; k < 20; ++k) {
    a.next(dut, now += kMs);
    b.next(dut, now);
  }
  now += 200 * kMs;  // A silent for twice the timeout
}
}  // namespace

TEST(InputGate, WhenParkedACompetingPublisherNeverTakesOverAndARestartedOneOnlyOnceParked) {
  InputGate dut(settings());  // kWhenParked, the default
  Stream a{kA, 0}, b{kB, 70000}, c{kC, 90000};
  std::int64_t now = 0;
  compete_then_silence(dut, a, b, now);
  GateContext moving, parked;
  parked.parked = true;
  // B published while A was live: it never takes over by itself, moving or parked
  EXPECT_EQ(dut.check(sample(++b.sequence, now), kB, now, moving), GateVerdict::kForeignPublisher);
  EXPECT_EQ(dut.check(sample(++b.sequence, now += kMs), kB, now, parked), GateVerdict::kForeignPublisher);
  // C, first heard after A fell silent (a restarted simulator): not while the platform moves …
  EXPECT_EQ(dut.check(sample(++c.sequence, now += kMs), kC, now, moving), GateVerdict::kForeignPublisher);
  EXPECT_EQ(dut.followed(), kA);
  // … but once it is parked
  EXPECT_EQ(dut.check(sample(++c.sequence, now += kMs), kC, now, parked), GateVerdict::kSequenceJump);
  EXPECT_EQ(dut.followed(), kC);
  EXPECT_EQ(dut.previous(), kA);
  EXPECT_FALSE(dut.taken_by_operator());
  // A, back, is now foreign; and A resuming before anyone took over keeps being followed (below)
  EXPECT_EQ(a.next(dut, now += kMs), GateVerdict::kForeignPublisher);
}

TEST(InputGate, AFollowedPublisherThatStallsIsFollowedOnWhenItResumes) {
  InputGate dut(settings());
  Stream a{kA, 0}, b{kB, 70000};
  std::int64_t now = 0;
  compete_then_silence(dut, a, b, now);  // a 0.2 s stall of A, B publishing throughout
  GateContext parked;
  parked.parked = true;
  for (int k = 0; k < 10; ++k) ASSERT_EQ(b.next(dut, now += kMs), GateVerdict::kForeignPublisher);
  // A resumes (21 sequence numbers on: within the window) and is followed on, B still ignored
  a.sequence += 20;
  EXPECT_EQ(a.next(dut, now += kMs), GateVerdict::kAccepted);
  EXPECT_EQ(dut.check(sample(++b.sequence, now), kB, now, parked), GateVerdict::kForeignPublisher);
  EXPECT_EQ(dut.followed(), kA);
  EXPECT_EQ(dut.takeovers(), 1u);
}

TEST(InputGate, TheOperatorsChoiceIsTakenWhileParkedOrSilentAndTheOperatorPolicyNeverTakesOverByItself) {
  InputGateSettings s = settings();
  s.takeover = TakeoverPolicy::kOperator;
  InputGate dut(s);
  Stream a{kA, 0}, b{kB, 70000}, c{kC, 90000};
  std::int64_t now = 0;
  for (int k = 0; k < 20; ++k) {
    a.next(dut, now += kMs);
    b.next(dut, now);
  }
  GateContext choose_b;
  choose_b.chosen = kB;
  // While A is live and the platform moves, even the operator's choice waits (the server refuses it)
  EXPECT_EQ(dut.check(sample(++b.sequence, now), kB, now, choose_b), GateVerdict::kForeignPublisher);
  // Parked: taken at B's next sample
  choose_b.parked = true;
  EXPECT_EQ(dut.check(sample(++b.sequence, now += kMs), kB, now, choose_b), GateVerdict::kSequenceJump);
  EXPECT_EQ(dut.followed(), kB);
  EXPECT_TRUE(dut.taken_by_operator());
  EXPECT_EQ(dut.previous(), kA);
  // kOperator: B silent, C new, parked: nobody takes over by itself
  now += 500 * kMs;
  GateContext parked;
  parked.parked = true;
  for (int k = 0; k < 5; ++k) ASSERT_EQ(c.next(dut, now += kMs), GateVerdict::kForeignPublisher);
  EXPECT_EQ(dut.followed(), kB);
  EXPECT_EQ(dut.check(sample(++c.sequence, now += kMs), kC, now, parked), GateVerdict::kForeignPublisher);
  // and the operator may choose C: the followed one is silent
  GateContext choose_c;
  choose_c.chosen = kC;
  EXPECT_EQ(dut.check(sample(++c.sequence, now += kMs), kC, now, choose_c), GateVerdict::kSequenceJump);
  EXPECT_EQ(dut.followed(), kC);
}
