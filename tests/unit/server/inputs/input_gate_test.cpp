// The input gate as a pure function of (message, publication, now): which VehicleState samples the
// control loop may use, and why the others are refused.
#include <gtest/gtest.h>

#include <limits>

#include "tests/unit/support/allocation_counter.hpp"
#include "server/inputs/input_gate.hpp"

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
  EXPECT_EQ(dut.check(sample(std::numeric_limits<std::uint64_t>::max(), 1000 * kMs), kA, 1000 * kMs),
            GateVerdict::kSequenceJump);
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
  EXPECT_EQ(dut.check(sample(last, static_cast<std::int64_t>(last) * kMs), kA, 2001 * kMs), GateVerdict::kStaleSequence);
  // Far behind (today's "restarted publisher" rule accepted anything 1000 behind): refused too.
  for (std::uint64_t back : {1u, 50u, 999u, 1000u, 1001u, 1500u, 4000u})
    EXPECT_EQ(dut.check(sample(last - back, static_cast<std::int64_t>(last - back) * kMs), kA, 2001 * kMs),
              GateVerdict::kStaleSequence) << back;
  EXPECT_EQ(dut.check(sample(0, 0), kA, 2001 * kMs), GateVerdict::kStaleSequence);
  // A newer sequence number with a stamp not after the last accepted one.
  EXPECT_EQ(dut.check(sample(last + 1, static_cast<std::int64_t>(last) * kMs), kA, 2001 * kMs), GateVerdict::kStaleStamp);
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

TEST(InputGate, ASecondLivePublisherIsIgnoredUntilTheFollowedOneIsSilent) {
  InputGate dut(settings());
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
