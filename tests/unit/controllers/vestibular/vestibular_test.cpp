// Vestibular models against analytic step responses (partial fractions computed here, not by the
// library) and steady-state gains; the dead zones of the nonlinear models.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "controllers/vestibular/vestibular_model.hpp"

namespace v = otolith::vestibular;

namespace {
// Step response of N(s)/∏(T_i s + 1) for a unit step, by residues at s = 0 and s = −1/T_i
// (distinct time constants). N given as a lambda.
template <typename Num>
double step_response(Num num, const std::vector<double>& time_constants, double t) {
  auto den = [&](double s) {
    double d = 1.0;
    for (double tc : time_constants) d *= tc * s + 1.0;
    return d;
  };
  double y = num(0.0) / den(0.0);  // residue at s = 0 of N/(s D)
  for (std::size_t i = 0; i < time_constants.size(); ++i) {
    const double p = -1.0 / time_constants[i];
    double rest = time_constants[i];  // D(s) = (T_i s + 1)·rest(s) → derivative factor T_i
    for (std::size_t j = 0; j < time_constants.size(); ++j)
      if (j != i) rest *= time_constants[j] * p + 1.0;
    y += num(p) / (p * rest) * std::exp(p * t);
  }
  return y;
}
}  // namespace

TEST(Vestibular, CanalStepResponseIsExactAtEverySampleTimeForAnySampleTime) {
  const v::CanalParameters pitch = v::reid_nahon_parameters().canal[1];
  for (double dt : {0.001, 0.01, 0.05, 0.2}) {
    v::SemicircularCanal dut(pitch, dt, false);
    double worst = 0.0;
    for (int k = 1; k <= static_cast<int>(20.0 / dt); ++k) {
      const double y = dut.step(1.0);  // ω = 1 rad/s from t = 0; output at t = (k−1)·dt
      const double expected = step_response([&](double s) { return pitch.t_long_s * pitch.t_adapt_s * s * s; },
                                            {pitch.t_adapt_s, pitch.t_long_s, pitch.t_short_s}, (k - 1) * dt);
      worst = std::max(worst, std::abs(y - expected));
    }
    EXPECT_LT(worst, 1e-9) << "dt = " << dt;
  }
}

TEST(Vestibular, CanalFeelsAConstantRotationFadeAway) {
  // A sustained rotation is felt at first (≈ the rate in the mid band) and then not at all.
  v::SemicircularCanal dut(v::reid_nahon_parameters().canal[2], 0.01, false);
  double peak = 0.0, last = 0.0;
  for (int k = 0; k < 20000; ++k) {
    last = dut.step(0.5);
    peak = std::max(peak, last);
  }
  EXPECT_GT(peak, 0.4);
  EXPECT_LT(std::abs(last), 0.01);
}

TEST(Vestibular, OtolithStepResponseAndSteadyStateGain) {
  const v::OtolithParameters x = v::reid_nahon_parameters().otolith[0];
  const double dt = 0.01;
  v::Otolith dut(x, dt, false);
  double y = 0.0;
  for (int k = 1; k <= 6000; ++k) {
    y = dut.step(2.0);
    const double expected = 2.0 * step_response([&](double s) { return x.gain * (x.tau_adapt_s * s + 1.0); },
                                                {x.tau_long_s, x.tau_short_s}, (k - 1) * dt);
    ASSERT_NEAR(y, expected, 1e-9) << "k = " << k;
  }
  EXPECT_NEAR(y, 0.4 * 2.0, 1e-3);  // DC gain K
}

TEST(Vestibular, NonlinearOtolithDoesNotFeelASubThresholdForce) {
  v::Otolith dut(v::reid_nahon_parameters().otolith[0], 0.01, true);
  double peak = 0.0;
  for (int k = 0; k < 3000; ++k) peak = std::max(peak, std::abs(dut.step(0.15)));  // < 0.17
  EXPECT_EQ(peak, 0.0);
}

TEST(Vestibular, NonlinearOtolithSteadyStateIsTheForceBeyondTheThreshold) {
  const v::OtolithParameters x = v::reid_nahon_parameters().otolith[0];
  v::Otolith dut(x, 0.01, true);
  double y = 0.0;
  for (int k = 0; k < 8000; ++k) y = dut.step(1.17);
  EXPECT_NEAR(y, x.gain * (1.17 - x.threshold_m_s2), 1e-4);
}

TEST(Vestibular, NonlinearCanalIgnoresTiltCoordinationRates) {
  // A tilt at 3.0°/s is under the 3.6°/s pitch threshold: not felt at all.
  v::SemicircularCanal dut(v::reid_nahon_parameters().canal[1], 0.01, true);
  double peak = 0.0;
  for (int k = 0; k < 500; ++k) peak = std::max(peak, std::abs(dut.step(3.0 * M_PI / 180)));
  EXPECT_EQ(peak, 0.0);
  // Above it, it is.
  v::SemicircularCanal fast(v::reid_nahon_parameters().canal[1], 0.01, true);
  for (int k = 0; k < 100; ++k) peak = std::max(peak, std::abs(fast.step(10.0 * M_PI / 180)));
  EXPECT_GT(peak, 0.05);
}

TEST(Vestibular, SystemSubtractsGravityOnZ) {
  v::VestibularSystem dut(v::reid_nahon_parameters(), 0.01, false);
  v::Sensation s;
  for (int k = 0; k < 1000; ++k) s = dut.step(otolith::Vec3(0, 0, -otolith::kGravity), otolith::Vec3::Zero());
  EXPECT_EQ(s.specific_force.norm(), 0.0);  // at rest nothing is felt
  EXPECT_EQ(s.angular_velocity.norm(), 0.0);
}

TEST(Vestibular, RejectsNonPositiveTimeConstants) {
  v::CanalParameters bad = v::reid_nahon_parameters().canal[0];
  bad.t_short_s = 0.0;
  EXPECT_THROW(v::SemicircularCanal(bad, 0.01, false), std::invalid_argument);
}
