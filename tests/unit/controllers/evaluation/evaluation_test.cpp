// The offline evaluator against known answers (docs/design/evaluation.md): alignment, window, the
// false-cue detector with known pulses, the felt score and gap_closed.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "controllers/evaluation/evaluation.hpp"

namespace ev = otolith::evaluation;
using otolith::PlatformState;
using otolith::Vec3;
using otolith::VehicleSample;
using otolith::cueing::CueInput;
using otolith::cueing::StepResult;

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kDt = 0.01;

// Yaw only: the vehicle's yaw rate, zero for the first 0.5 s, then a smooth swing.
double yaw_rate(double t) {
  return t < 0.5 ? 0.0 : 0.1 * std::sin(0.8 * (t - 0.5)) * std::sin(0.8 * (t - 0.5));
}

std::vector<VehicleSample> yaw_drive(double duration_s) {
  std::vector<VehicleSample> motion;
  for (int k = 0; k * kDt <= duration_s + 1e-9; ++k) {
    VehicleSample s;
    s.t = k * kDt;
    s.specific_force = Vec3(0.0, 0.0, -otolith::kGravity);
    s.angular_velocity = Vec3(0.0, 0.0, yaw_rate(s.t));
    motion.push_back(s);
  }
  return motion;
}

// A test algorithm that knows the drive and, at tick k, requests the yaw rate the vehicle has at
// t_(k+1) — exactly, as a constant-acceleration step the safety limiter passes unchanged. Correctly
// aligned (the command of tick k is the platform at t_(k+1)), the platform's rotation IS the car's.
class YawFollower final : public otolith::cueing::MotionCueingAlgorithm {
 public:
  std::string_view name() const override { return "yaw-follower"; }
  const std::vector<otolith::ParameterSpec>& parameter_specs() const override { return specs_; }
  void configure(const otolith::cueing::CueingContext&, const otolith::ParameterValues&) override {}
  void set_known_drive(std::shared_ptr<const std::vector<CueInput>> drive) override { drive_ = std::move(drive); }
  void activate(const PlatformState& current, const CueInput&) override {
    state_ = current;
    tick_ = 0;
  }
  StepResult update(const CueInput&, double dt, PlatformState& command) override {
    const std::size_t next = std::min(tick_ + 1, drive_->size() - 1);
    const double v_next = (*drive_)[next].angular_velocity.z();
    const double a = (v_next - state_.velocity(5)) / dt;
    state_.pose(5) += state_.velocity(5) * dt + 0.5 * a * dt * dt;
    state_.velocity(5) = v_next;
    state_.acceleration(5) = a;
    command = state_;
    ++tick_;
    return StepResult::kOk;
  }

 private:
  std::vector<otolith::ParameterSpec> specs_;
  std::shared_ptr<const std::vector<CueInput>> drive_;
  PlatformState state_;
  std::size_t tick_ = 0;
};

ev::EvaluationSettings settings(ev::MetricsWindow window = ev::MetricsWindow::kActive) {
  ev::EvaluationSettings s;
  s.context.sample_time_s = kDt;
  s.engine.engage_time_s = 2.0;
  s.window = window;
  return s;
}

// Step responses of the linear models in closed form (partial fractions), for the pulse tests.
double otolith_step(double t, const otolith::vestibular::OtolithParameters& p) {
  if (t <= 0.0) return 0.0;
  const double tl = p.tau_long_s, ts = p.tau_short_s, ta = p.tau_adapt_s;
  const double a = (ta - tl) / (tl - ts), b = (ts - ta) / (tl - ts);
  return p.gain * (1.0 + a * std::exp(-t / tl) + b * std::exp(-t / ts));
}
double canal_step(double t, const otolith::vestibular::CanalParameters& p) {
  if (t <= 0.0) return 0.0;
  // Y(s)/U = T_L T_A s² / Π(T_i s + 1); the step response is Σ_i r_i e^{p_i t} with
  // r_i = p_i / (T_S Π_{j≠i} (p_i − p_j)), p_i = −1/T_i.
  const double poles[3] = {-1.0 / p.t_adapt_s, -1.0 / p.t_long_s, -1.0 / p.t_short_s};
  double y = 0.0;
  for (int i = 0; i < 3; ++i) {
    double d = p.t_short_s;
    for (int j = 0; j < 3; ++j)
      if (j != i) d *= poles[i] - poles[j];
    y += poles[i] / d * std::exp(poles[i] * t);
  }
  return y;
}

// Records of a still car and a platform whose head motion (specific-force deviation, angular
// velocity) on channel c is a pulse of `amplitude` from t_on for `width` s, through the linear
// vestibular model as the evaluator runs it.
std::vector<ev::SampleRecord> pulse_records(std::size_t c, double amplitude, double t_on, double width,
                                            double duration) {
  const auto p = otolith::vestibular::reid_nahon_parameters();
  otolith::vestibular::VestibularSystem car(p, kDt, false), platform(p, kDt, false);
  std::vector<ev::SampleRecord> records;
  for (int k = 0; k * kDt < duration; ++k) {
    const double t = k * kDt;
    Vec3 f(0.0, 0.0, -otolith::kGravity), w = Vec3::Zero();
    const double u = (t >= t_on - 1e-9 && t < t_on + width - 1e-9) ? amplitude : 0.0;
    if (c < 3)
      f(static_cast<Eigen::Index>(c)) += u;
    else
      w(static_cast<Eigen::Index>(c - 3)) = u;
    ev::SampleRecord r;
    r.t = t;
    r.felt_vehicle = car.step(Vec3(0.0, 0.0, -otolith::kGravity), Vec3::Zero());
    r.felt_platform = platform.step(f, w);
    records.push_back(r);
  }
  return records;
}

// How many samples the analytic response of that pulse exceeds the threshold.
int analytic_perceived_samples(std::size_t c, double amplitude, double t_on, double width, double duration) {
  const auto p = otolith::vestibular::reid_nahon_parameters();
  int n = 0;
  for (int k = 0; k * kDt < duration; ++k) {
    const double t = k * kDt;
    const double y =
        c < 3 ? amplitude * (otolith_step(t - t_on, p.otolith[c]) - otolith_step(t - t_on - width, p.otolith[c]))
              : amplitude * (canal_step(t - t_on, p.canal[c - 3]) - canal_step(t - t_on - width, p.canal[c - 3]));
    n += std::abs(y) > ev::channel_threshold(p, c) ? 1 : 0;
  }
  return n;
}
}  // namespace

TEST(Evaluation, ThePlatformAtTkPlusOneIsComparedWithTheVehicleAtTkPlusOne) {
  // GIVEN an algorithm whose platform yaw rate at t_(k+1) is the car's at t_(k+1) (commanded at k)
  const auto motion = yaw_drive(8.0);
  // WHEN evaluated over every sample
  const auto r = ev::evaluate(motion, std::make_unique<YawFollower>(), settings(ev::MetricsWindow::kAll));
  // THEN the felt rotation is the car's exactly: the platform is not compared one sample early
  // (that pairing would leave an error of one sample's change of the felt yaw rate)
  EXPECT_EQ(r.limiter_active_samples, 0);
  EXPECT_LT(r.channels[5].rmse, 1e-15);
  EXPECT_NEAR(r.channels[5].correlation, 1.0, 1e-12);
  EXPECT_EQ(r.channels[5].delay_s, 0.0);
  EXPECT_FALSE(r.channels[5].delay_at_window_edge);
  EXPECT_LT(r.felt_score, 1e-12);
  EXPECT_EQ(r.false_cues, 0);
  // and each record holds the platform's state at its own instant (the command of the tick before)
  for (std::size_t k = 1; k < r.samples.size(); ++k)
    ASSERT_NEAR(r.samples[k].command.velocity(5), yaw_rate(motion[k].t), 1e-12) << k;
  // The old pairing (record k against the command of tick k) is measurably different: the felt yaw
  // rate changes by up to ~1e-3 rad/s per sample here.
  double max_step = 0.0;
  for (std::size_t k = 1; k < r.samples.size(); ++k)
    max_step = std::max(max_step, std::abs(r.samples[k].felt_vehicle.angular_velocity.z() -
                                           r.samples[k - 1].felt_vehicle.angular_velocity.z()));
  EXPECT_GT(max_step, 1e-4);
}

TEST(Evaluation, TheDefaultWindowIsTheActivePartOfTheRun) {
  const auto motion = yaw_drive(6.0);  // 601 samples
  const auto active = ev::evaluate(motion, std::make_unique<YawFollower>(), settings());
  const auto all = ev::evaluate(motion, std::make_unique<YawFollower>(), settings(ev::MetricsWindow::kAll));
  EXPECT_EQ(active.window, ev::MetricsWindow::kActive);
  EXPECT_EQ(all.window_samples, motion.size());
  // Engaging at tick 0 with a 2 s fade at 100 Hz: ticks 0..198 ENGAGING, tick 199 reaches fade 1
  // and is ACTIVE; record k holds the command of tick k − 1, so records 200.. are in the window.
  EXPECT_EQ(active.window_samples, motion.size() - 200);
  for (std::size_t k = 0; k < active.samples.size(); ++k) ASSERT_EQ(active.samples[k].in_window, k >= 200) << k;
  EXPECT_EQ(std::string(ev::window_name(ev::MetricsWindow::kActive)), "active");
  EXPECT_EQ(std::string(ev::window_name(ev::MetricsWindow::kAll)), "all");
}

TEST(Evaluation, EngagesAtTheStartAsAnOperatorWouldWhereTheRigDoesNotEngageByItself) {
  // GIVEN a configuration for a rig whose operator engages (engage.auto_engage false)
  const auto motion = yaw_drive(6.0);
  auto manual = settings();
  manual.engine.auto_engage = false;
  // WHEN it is evaluated THEN the run engages at tick 0 as with auto_engage: the same 200 records
  // outside the window (a run that never engaged would have none in it), the same score
  const auto by_operator = ev::evaluate(motion, std::make_unique<YawFollower>(), manual);
  const auto by_itself = ev::evaluate(motion, std::make_unique<YawFollower>(), settings());
  EXPECT_EQ(by_operator.window_samples, motion.size() - 200);
  EXPECT_EQ(by_operator.felt_score, by_itself.felt_score);
}

TEST(Evaluation, AFalseCueDuringTheEngageFadeIsCountedOnlyInTheWholeRunWindow) {
  // GIVEN a still car and a platform that yaws at 5°/s for 0.5 s during the fade (t = 0.5 s)
  auto records = pulse_records(5, 5.0 * kDeg, 0.5, 0.5, 6.0);
  std::vector<ev::SampleRecord> active = records;
  for (auto& r : active) r.in_window = r.t >= 2.0;
  const auto p = otolith::vestibular::reid_nahon_parameters();
  EXPECT_GT(ev::count_false_cues(records, p).by_channel[5], 0);
  EXPECT_EQ(ev::count_false_cues(active, p).samples, 0);
}

TEST(Evaluation, AFalseCueDuringTheEngageFadeIsCountedAsEngagingInEveryWindow) {
  // GIVEN a still car and a platform that surges at 0.5 m/s² for 0.5 s during the fade (t = 0.5 s),
  // the records before t = 2 s commanded while ENGAGING, the rest ACTIVE and alone in the window
  auto records = pulse_records(0, 0.5, 0.5, 0.5, 6.0);
  for (auto& r : records) {
    r.mode = r.t < 2.0 - 1e-9 ? otolith::cueing::CueingMode::kEngaging : otolith::cueing::CueingMode::kActive;
    r.in_window = !(r.t < 2.0 - 1e-9);
  }
  const auto p = otolith::vestibular::reid_nahon_parameters();
  // THEN the window sees none of it, the ENGAGING count every sample the closed-form response is
  // beyond the threshold before t = 2 s, on f_x alone
  EXPECT_EQ(ev::count_false_cues(records, p).samples, 0);
  const ev::FalseCueCount engaging = ev::count_engaging_false_cues(records, p);
  const int expected = analytic_perceived_samples(0, 0.5, 0.5, 0.5, 2.0);
  EXPECT_GT(expected, 0);
  EXPECT_EQ(engaging.by_channel[0], expected);
  EXPECT_EQ(engaging.samples, expected);
  for (std::size_t c = 1; c < 6; ++c) EXPECT_EQ(engaging.by_channel[c], 0) << c;
}

TEST(FalseCues, AHalfSecondFalseSurgeOfHalfAMeterPerSecondSquaredIsPerceived) {
  // 0.5 s of 0.5 m/s² on the platform, the car still: the linear otolith's f̂ peaks at
  // 0.5·K·(1 + a e^{-0.5/τ_L} + b e^{-0.5/τ_S}) ≈ 0.26 m/s² > 0.17 (closed form above).
  const auto records = pulse_records(0, 0.5, 1.0, 0.5, 8.0);
  const auto count = ev::count_false_cues(records, otolith::vestibular::reid_nahon_parameters());
  const int expected = analytic_perceived_samples(0, 0.5, 1.0, 0.5, 8.0);
  EXPECT_GT(expected, 10);  // the closed form itself perceives it for a while
  EXPECT_NEAR(count.by_channel[0], expected, 1);
  EXPECT_EQ(count.samples, count.by_channel[0]);
  // A braking car with the same pulse (both felt, opposite signs) is a false cue too.
  auto opposite = records;
  const auto car = pulse_records(0, -0.5, 1.0, 0.5, 8.0);
  for (std::size_t k = 0; k < opposite.size(); ++k) opposite[k].felt_vehicle = car[k].felt_platform;
  EXPECT_NEAR(ev::count_false_cues(opposite, otolith::vestibular::reid_nahon_parameters()).by_channel[0], expected, 1);
  // The same pulse in the car as well is no false cue.
  auto same = records;
  for (auto& r : same) r.felt_vehicle = r.felt_platform;
  EXPECT_EQ(ev::count_false_cues(same, otolith::vestibular::reid_nahon_parameters()).samples, 0);
}

TEST(FalseCues, AHalfSecondFalseRollOfFiveDegreesPerSecondIsPerceived) {
  const auto records = pulse_records(3, 5.0 * kDeg, 1.0, 0.5, 6.0);
  const auto count = ev::count_false_cues(records, otolith::vestibular::reid_nahon_parameters());
  const int expected = analytic_perceived_samples(3, 5.0 * kDeg, 1.0, 0.5, 6.0);
  // ω̂ ≈ 5°/s (1 − e^{−t/T_S}) crosses 3°/s after ≈ 0.09 s and falls below it ≈ 0.04 s after the
  // pulse: ≈ 45 samples.
  EXPECT_NEAR(expected, 45, 3);
  EXPECT_NEAR(count.by_channel[3], expected, 1);
}

TEST(FalseCues, SubThresholdPulsesAreNotCounted) {
  const auto p = otolith::vestibular::reid_nahon_parameters();
  // 0.5 s of 0.2 m/s² peaks at ≈ 0.105 m/s² felt; 0.5 s of 2°/s at ≈ 1.9°/s: under 0.17 and 3°/s.
  EXPECT_EQ(analytic_perceived_samples(0, 0.2, 1.0, 0.5, 8.0), 0);
  EXPECT_EQ(ev::count_false_cues(pulse_records(0, 0.2, 1.0, 0.5, 8.0), p).samples, 0);
  EXPECT_EQ(ev::count_false_cues(pulse_records(3, 2.0 * kDeg, 1.0, 0.5, 6.0), p).samples, 0);
  // A sustained 0.3 m/s² (a slow tilt's residue) is felt only while its onset lasts.
  const auto sustained = pulse_records(1, 0.3, 1.0, 20.0, 20.0);
  const int n = ev::count_false_cues(sustained, p).by_channel[1];
  EXPECT_NEAR(n, analytic_perceived_samples(1, 0.3, 1.0, 20.0, 20.0), 1);
  EXPECT_LT(n, 1900);
}

TEST(FalseCues, Definition) {
  EXPECT_FALSE(ev::is_false_cue(0.0, 0.0, 0.17));   // nothing felt anywhere
  EXPECT_TRUE(ev::is_false_cue(0.0, 0.2, 0.17));    // felt on the platform only
  EXPECT_FALSE(ev::is_false_cue(0.0, 0.16, 0.17));  // under the threshold
  EXPECT_FALSE(ev::is_false_cue(0.3, 0.0, 0.17));   // a missing cue is not a false one
  EXPECT_FALSE(ev::is_false_cue(0.3, 0.2, 0.17));   // same direction
  EXPECT_TRUE(ev::is_false_cue(0.3, -0.2, 0.17));   // both felt, opposite directions
  EXPECT_TRUE(ev::is_false_cue(0.1, -0.2, 0.17));   // the car's is not felt: felt on the platform only
}

TEST(FeltScore, HandComputedOnATinySeries) {
  const auto p = otolith::vestibular::reid_nahon_parameters();
  std::vector<ev::SampleRecord> r(3);
  // sample 0: platform f_x one threshold off (e = 1 on one of six channels)
  r[0].felt_platform.specific_force.x() = 0.17;
  // sample 1: vehicle w_z at its threshold, platform at twice it (e = 1); f_z half a threshold (e = 0.5)
  r[1].felt_vehicle.angular_velocity.z() = 2.6 * kDeg;
  r[1].felt_platform.angular_velocity.z() = 5.2 * kDeg;
  r[1].felt_platform.specific_force.z() = -0.14;
  // sample 2: outside the window, a huge error that must not count
  r[2].felt_platform.angular_velocity.x() = 100.0;
  r[2].in_window = false;
  // √((1 + 1 + 0.25) / (6 · 2))
  EXPECT_NEAR(ev::felt_score(r, p), std::sqrt(2.25 / 12.0), 1e-12);
  // the series form gives the same
  std::array<std::vector<double>, 6> v, q;
  for (std::size_t c = 0; c < 6; ++c) {
    v[c] = {0.0, c == 5 ? 2.6 * kDeg : 0.0};
    q[c] = {c == 0 ? 0.17 : 0.0, c == 5 ? 5.2 * kDeg : (c == 2 ? -0.14 : 0.0)};
  }
  EXPECT_NEAR(ev::felt_score(v, q, p), std::sqrt(2.25 / 12.0), 1e-12);
  EXPECT_EQ(ev::felt_score(std::vector<ev::SampleRecord>{}, p), 0.0);
}

TEST(GapClosed, ShareOfTheWayFromClassicalToTheOracle) {
  EXPECT_NEAR(*ev::gap_closed(0.6, 1.0, 0.2), 0.5, 1e-12);
  EXPECT_NEAR(*ev::gap_closed(1.0, 1.0, 0.2), 0.0, 1e-12);
  EXPECT_NEAR(*ev::gap_closed(0.2, 1.0, 0.2), 1.0, 1e-12);
  EXPECT_NEAR(*ev::gap_closed(1.4, 1.0, 0.2), -0.5, 1e-12);  // worse than classical: negative
  EXPECT_FALSE(ev::gap_closed(0.6, 0.7, 0.7).has_value());   // no gap to close
  EXPECT_FALSE(ev::gap_closed(0.6, NAN, 0.7).has_value());
}

TEST(GapClosed, AgainstTheRulesOracleAndTheUnconstrainedOneForEveryResultButEachReference) {
  auto make = [](const char* label, double score) {
    ev::AlgorithmEvaluation r;
    r.algorithm = label;
    r.felt_score = score;
    return r;
  };
  // GIVEN both oracles among the results (fake scores), and the classical washout
  std::vector<ev::AlgorithmEvaluation> results = {make("classical", 1.2), make("mpc", 0.8), make("oracle", 0.2),
                                                  make("mpc:reference_method=2", 1.3), make("oracle, rules", 0.4)};
  ev::GapReferences refs;
  refs.classical = 0;
  refs.oracle = 4;
  refs.oracle_free = 2;
  const auto ref = ev::assign_gap_closed(results, refs);
  ASSERT_TRUE(ref.has_value());
  EXPECT_TRUE(ref->classical_is_a_result && ref->oracle_is_a_result && ref->oracle_free_is_a_result);
  EXPECT_EQ(ref->classical_felt_score, 1.2);
  EXPECT_EQ(*ref->oracle_felt_score, 0.4);
  EXPECT_EQ(*ref->oracle_free_felt_score, 0.2);
  // gap_closed: (1.2 − s)/(1.2 − 0.4); gap_closed_free: (1.2 − s)/(1.2 − 0.2)
  EXPECT_NEAR(*results[0].gap_closed, 0.0, 1e-12);
  EXPECT_NEAR(*results[1].gap_closed, 0.5, 1e-12);
  EXPECT_NEAR(*results[1].gap_closed_free, 0.4, 1e-12);
  EXPECT_NEAR(*results[2].gap_closed, 1.25, 1e-12);  // the unconstrained oracle beyond the rules' limit
  EXPECT_FALSE(results[2].gap_closed_free.has_value());
  EXPECT_NEAR(*results[3].gap_closed, -0.125, 1e-12);
  EXPECT_FALSE(results[4].gap_closed.has_value());
  EXPECT_NEAR(*results[4].gap_closed_free, 0.8, 1e-12);  // the rules oracle's share of the free gap

  // WHEN classical and the rules oracle were not requested: against the reference scores given
  std::vector<ev::AlgorithmEvaluation> without = {make("oracle", 0.5), make("adaptive", 1.0)};
  ev::GapReferences partial;
  partial.oracle_free = 0;
  partial.oracle_score = 0.75;
  EXPECT_FALSE(ev::assign_gap_closed(without, partial).has_value());  // no classical score at all
  EXPECT_FALSE(without[1].gap_closed.has_value());
  partial.classical_score = 1.5;
  const auto ref2 = ev::assign_gap_closed(without, partial);
  ASSERT_TRUE(ref2.has_value());
  EXPECT_FALSE(ref2->classical_is_a_result);
  EXPECT_FALSE(ref2->oracle_is_a_result);
  EXPECT_TRUE(ref2->oracle_free_is_a_result);
  EXPECT_NEAR(*without[1].gap_closed, (1.5 - 1.0) / (1.5 - 0.75), 1e-12);
  EXPECT_NEAR(*without[1].gap_closed_free, 0.5, 1e-12);
  EXPECT_NEAR(*without[0].gap_closed, (1.5 - 0.5) / (1.5 - 0.75), 1e-12);

  // Degenerate: classical as good as the rules oracle → gap_closed null for everyone
  std::vector<ev::AlgorithmEvaluation> flat = {make("classical", 0.7), make("oracle", 0.7), make("mpc", 0.6)};
  ev::GapReferences flat_refs;
  flat_refs.classical = 0;
  flat_refs.oracle = 1;
  ASSERT_TRUE(ev::assign_gap_closed(flat, flat_refs).has_value());
  for (const auto& r : flat) EXPECT_FALSE(r.gap_closed.has_value() || r.gap_closed_free.has_value()) << r.algorithm;

  // No oracle: nothing set
  std::vector<ev::AlgorithmEvaluation> none = {make("classical", 1.0), make("mpc", 0.5)};
  ev::GapReferences no_oracle;
  no_oracle.classical = 0;
  EXPECT_FALSE(ev::assign_gap_closed(none, no_oracle).has_value());
  EXPECT_FALSE(none[1].gap_closed.has_value());
}
