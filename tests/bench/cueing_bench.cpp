// Google Benchmark: the cost of one control tick's computation (engine step with the classical
// washout and the safety limiter, plus the perception monitor), and of the pieces.
#include <benchmark/benchmark.h>

#include "controllers/classical/classical_washout.hpp"
#include "controllers/evaluation/perception.hpp"
#include "controllers/supervisor/cueing_engine.hpp"
#include "controllers/vehicle/scenarios.hpp"

using namespace otolith;

namespace {
std::unique_ptr<cueing::MotionCueingAlgorithm> classical(const cueing::CueingContext& c) {
  auto a = std::make_unique<cueing::ClassicalWashout>();
  a->configure(c, ParameterValues::resolve(cueing::ClassicalWashout::specs(), {}));
  return a;
}
const std::vector<VehicleSample>& motion() {
  static const auto m = vehicle::generate_scenario("thesis-lane-change-brake", 100.0);
  return m;
}
}  // namespace

static void BM_EngineStepClassical(benchmark::State& state) {
  cueing::CueingContext c;
  cueing::CueingEngine engine(c, {}, classical(c));
  std::size_t k = 0;
  for (auto _ : state) {
    const auto& out = engine.step(&motion()[k], true);
    benchmark::DoNotOptimize(out.command.pose.data());
    k = (k + 1) % motion().size();
  }
}
BENCHMARK(BM_EngineStepClassical);

static void BM_ClassicalUpdate(benchmark::State& state) {
  cueing::CueingContext c;
  auto a = classical(c);
  PlatformState cmd;
  std::size_t k = 0;
  for (auto _ : state) {
    a->update(motion()[k], 0.01, cmd);
    benchmark::DoNotOptimize(cmd.pose.data());
    k = (k + 1) % motion().size();
  }
}
BENCHMARK(BM_ClassicalUpdate);

static void BM_SafetyLimiterStep(benchmark::State& state) {
  platform::SafetyLimiter limiter(platform::chalmers_workspace(), 0.01);
  PlatformState request;
  double t = 0;
  for (auto _ : state) {
    request.pose.setConstant(0.05 * std::sin(t));
    t += 0.01;
    benchmark::DoNotOptimize(limiter.step(request).pose.data());
  }
}
BENCHMARK(BM_SafetyLimiterStep);

static void BM_PerceptionMonitorStep(benchmark::State& state) {
  cueing::CueingContext c;
  evaluation::PerceptionMonitor monitor(c.vestibular, 0.01, Vec3(0, 0, -1));
  PlatformState cmd;
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(&monitor.step(motion()[k], cmd));
    k = (k + 1) % motion().size();
  }
}
BENCHMARK(BM_PerceptionMonitorStep);

BENCHMARK_MAIN();
