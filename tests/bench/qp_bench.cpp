// Google Benchmark on recorded MPC QP sequences (one core):
//  (a) thesis profile (Ts 0.05 s, Hp 18, Hu = Hc = 6): our Goldfarb–Idnani solver, warm-started as
//      the MPC runs it, against quadprog's Goldfarb–Idnani (Debian r-cran-quadprog, qpgen2_, loaded
//      with dlopen, H pre-factored for it too: it receives R⁻¹ with H = RᵀR and ierr = 1);
//  (b) platform-rate profile (Ts 0.01 s, Hp 200, 8 blocked moves, Hc 200): the whole MPC step,
//      building the QP included, at 100 Hz.
// Per-solve times are reported as counters: median_us, p99_us, max_us, mean iterations.
#include <benchmark/benchmark.h>
#include <dlfcn.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>

#include "controllers/evaluation/evaluation.hpp"
#include "controllers/mpc/mpc_cueing.hpp"
#include "controllers/vehicle/scenarios.hpp"

using namespace otolith;

namespace {
struct RecordedQp {
  Eigen::VectorXd f, lb, ub, lba, uba, x;
  int iterations;
  qp::SolveStatus status;
  std::size_t hessian;       // index into Sequence::hessians: the cost this QP was solved with
  Eigen::MatrixXd leg_rows;  // workspace actuators/both: the leg rows of A for this QP (re-linearized)
};
struct Sequence {
  // The MPC keeps two costs (driving, and the standstill cost while the car stands still), each
  // with its own solver: every QP is replayed with the Hessian it was solved with.
  std::vector<Eigen::MatrixXd> hessians;
  Eigen::MatrixXd a;
  Eigen::Index leg_first = 0;  // first leg row of A (= rows: none)
  std::vector<RecordedQp> qps;
};

platform::WorkspaceMode workspace_arg(std::int64_t arg) {
  return arg == 0   ? platform::WorkspaceMode::kBox
         : arg == 1 ? platform::WorkspaceMode::kActuators
                    : platform::WorkspaceMode::kBoth;
}

std::map<std::string, ParameterValue> profile(const std::string& name) {
  std::map<std::string, ParameterValue> o;
  o["profile"].choice = name;
  return o;
}

// Runs the MPC on the 60 s thesis scenario and records every QP it solved (with the workspace
// box, or the legs' rows of every QP with actuators or both: leg_rows all, so that every QP has
// all of them, as the solver benchmark needs).
const Sequence& thesis_sequence(platform::WorkspaceMode mode = platform::WorkspaceMode::kBox) {
  static std::map<platform::WorkspaceMode, Sequence> cache;
  auto found = cache.find(mode);
  if (found != cache.end()) return found->second;
  Sequence& s = cache[mode];
  evaluation::EvaluationSettings settings;
  settings.engine.vehicle_head_offset_m = Vec3(0.0, -0.37, -0.65);
  settings.context.workspace = mode;
  auto mpc = std::make_unique<mpc::MpcCueing>();
  auto overrides = profile("thesis");
  overrides["leg_rows"].choice = "all";
  mpc->configure(settings.context, ParameterValues::resolve(mpc::MpcCueing::specs(), overrides));
  const Eigen::Index legs = platform::enforces_legs(mode) ? 36 : 0;  // 6 legs × Hc 6
  mpc->set_qp_observer([&s, legs](const mpc::QpRecord& q) {
    if (s.a.size() == 0) {
      s.a = *q.constraint_matrix;
      s.leg_first = s.a.rows() - legs;
    }
    std::size_t h = 0;
    while (h < s.hessians.size() && s.hessians[h] != *q.hessian) ++h;
    if (h == s.hessians.size()) s.hessians.push_back(*q.hessian);
    s.qps.push_back({*q.linear_term, *q.lower_bounds, *q.upper_bounds, *q.constraint_lower, *q.constraint_upper,
                     *q.solution, q.info.iterations, q.info.status, h, q.constraint_matrix->bottomRows(legs)});
  });
  evaluation::evaluate(vehicle::generate_scenario("thesis-accelerate-lane-change-brake", 100.0), std::move(mpc),
                       settings);
  return s;
}

void report(benchmark::State& state, std::vector<double> us, double iterations, std::size_t n) {
  std::sort(us.begin(), us.end());
  state.counters["median_us"] = us[us.size() / 2];
  state.counters["p99_us"] = us[static_cast<std::size_t>(0.99 * static_cast<double>(us.size() - 1))];
  state.counters["max_us"] = us.back();
  state.counters["mean_iterations"] = iterations / static_cast<double>(n);
  state.counters["qps"] = static_cast<double>(n);
}

void report_active(benchmark::State& state, const std::vector<int>& active) {
  double sum = 0.0;
  int most = 0;
  for (int a : active) {
    sum += a;
    most = std::max(most, a);
  }
  state.counters["mean_active"] = active.empty() ? 0.0 : sum / static_cast<double>(active.size());
  state.counters["max_active"] = most;
}

// Arg: 0 box, 1 actuators, 2 both. With legs, the leg rows of every QP are set before its solve
// (update_constraint_rows, timed separately as update_us) as the MPC does.
void BM_ThesisQp_Otolith(benchmark::State& state) {
  const Sequence& seq = thesis_sequence(workspace_arg(state.range(0)));
  qp::SolverSettings settings;
  settings.max_iterations = 200;
  std::vector<qp::QpSolver> solvers(seq.hessians.size());
  for (std::size_t h = 0; h < solvers.size(); ++h) solvers[h].setup(seq.hessians[h], seq.a, settings);
  Eigen::MatrixXd a = seq.a;
  const Eigen::Index legs = a.rows() - seq.leg_first;
  std::vector<double> us, update_us;
  std::vector<int> active;
  double iterations = 0;
  std::size_t solved = 0;
  for (auto _ : state) {
    std::size_t previous = seq.hessians.size();
    for (const RecordedQp& q : seq.qps) {
      qp::QpSolver& solver = solvers[q.hessian];
      if (q.hessian != previous) solver.reset_warm_start();  // as the MPC does when its cost changes
      previous = q.hessian;
      solver.update_linear_term(q.f);
      solver.update_bounds(q.lb, q.ub);
      solver.update_constraint_bounds(q.lba, q.uba);
      if (legs > 0) {
        a.bottomRows(legs) = q.leg_rows;
        const auto u0 = std::chrono::steady_clock::now();
        solver.update_constraint_rows(a, seq.leg_first, legs);
        update_us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - u0).count());
      }
      const auto t0 = std::chrono::steady_clock::now();
      solver.solve(true);
      us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
      iterations += solver.info().iterations;
      active.push_back(solver.info().active_constraints);
      ++solved;
    }
  }
  report(state, us, iterations, solved);
  report_active(state, active);
  state.counters["constraint_rows"] = static_cast<double>(seq.a.rows());
  if (!update_us.empty()) {
    std::sort(update_us.begin(), update_us.end());
    state.counters["update_median_us"] = update_us[update_us.size() / 2];
    state.counters["update_p99_us"] =
        update_us[static_cast<std::size_t>(0.99 * static_cast<double>(update_us.size() - 1))];
  }
}
BENCHMARK(BM_ThesisQp_Otolith)->Arg(0)->Arg(1)->Arg(2)->ArgName("workspace")->Unit(benchmark::kMillisecond);

// quadprog: min ½xᵀDx − dᵀx s.t. Aᵀx ≥ b (the first meq rows equalities), Fortran column-major.
using Qpgen2 = void (*)(double* dmat, double* dvec, int* fddmat, int* n, double* sol, double* lagr, double* crval,
                        double* amat, double* bvec, int* fdamat, int* q, int* meq, int* iact, int* nact, int* iter,
                        double* work, int* ierr);

Qpgen2 load_quadprog() {
  void* lib = dlopen("/usr/lib/R/site-library/quadprog/libs/quadprog.so", RTLD_NOW);
  return lib ? reinterpret_cast<Qpgen2>(dlsym(lib, "qpgen2_")) : nullptr;
}

// quadprog is handed each QP as one-sided rows Aᵀx ≥ b, only those with a finite bound (our
// solver's absent bounds are ±1e20 and it skips them; quadprog would carry them as rows: same
// solutions here, twice the rows, a p99 of 1.3 ms instead of 0.19). Each QP is solved with the
// Hessian it was recorded with (driving or standstill cost, R⁻¹ of each factored before the timed
// loop): the 2.3 difference once reported came from replaying the 278 standstill QPs with the
// driving Hessian, not from either solver. The comparison covers the QPs both solve (ours
// kSolved, quadprog ierr 0); the counters say how many, and the worst QP's objective and
// constraint violation under each solution.
void BM_ThesisQp_Quadprog(benchmark::State& state) {
  const Qpgen2 qpgen2 = load_quadprog();
  if (qpgen2 == nullptr) {
    state.SkipWithError("quadprog not installed (r-cran-quadprog)");
    return;
  }
  const Sequence& seq = thesis_sequence();
  int n = static_cast<int>(seq.a.cols());
  const int m = static_cast<int>(seq.a.rows());
  constexpr double kAbsent = 1e19;  // a bound at least this large is absent (the solver's infinity is 1e20)
  struct OneSided {
    Eigen::MatrixXd amat;  // n × q: column j is row j of the one-sided rows
    Eigen::VectorXd bvec;
  };
  std::vector<OneSided> problems;
  problems.reserve(seq.qps.size());
  for (const RecordedQp& qq : seq.qps) {
    std::vector<Eigen::VectorXd> columns;
    std::vector<double> bounds;
    auto add = [&](const Eigen::VectorXd& row, double bound) {
      if (std::abs(bound) >= kAbsent) return;
      columns.push_back(row);
      bounds.push_back(bound);
    };
    for (int r = 0; r < m; ++r) {
      add(seq.a.row(r).transpose(), qq.lba(r));    //  A_r x ≥ lbA_r
      add(-seq.a.row(r).transpose(), -qq.uba(r));  // −A_r x ≥ −ubA_r
    }
    for (int k = 0; k < n; ++k) {
      add(Eigen::VectorXd::Unit(n, k), qq.lb(k));
      add(-Eigen::VectorXd::Unit(n, k), -qq.ub(k));
    }
    OneSided p{Eigen::MatrixXd(n, static_cast<Eigen::Index>(columns.size())),
               Eigen::VectorXd(static_cast<Eigen::Index>(bounds.size()))};
    for (std::size_t c = 0; c < columns.size(); ++c) {
      p.amat.col(static_cast<Eigen::Index>(c)) = columns[c];
      p.bvec(static_cast<Eigen::Index>(c)) = bounds[c];
    }
    problems.push_back(std::move(p));
  }
  // Pre-factored: H = RᵀR, pass R⁻¹ (upper triangular) with ierr = 1.
  std::vector<Eigen::MatrixXd> r_inv;
  for (const Eigen::MatrixXd& h : seq.hessians) {
    const Eigen::MatrixXd r = h.llt().matrixU();
    r_inv.push_back(r.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(n, n)));
  }
  const int q_max = 2 * m + 2 * n;
  Eigen::MatrixXd dmat(n, n);
  Eigen::VectorXd dvec(n), sol(n), lagr(q_max);
  Eigen::VectorXi iact(q_max);
  const int rr = std::min(n, q_max);
  Eigen::VectorXd work(2 * n + rr * (rr + 5) / 2 + 2 * q_max + 1);
  int iter[2], nact = 0, meq = 0;
  double crval = 0;
  std::vector<double> us;
  double iterations = 0;
  std::size_t solved = 0, compared = 0, quadprog_failed = 0;
  double worst_difference = 0.0;
  std::array<double, 4> worst_objectives{};
  for (auto _ : state) {
    compared = quadprog_failed = 0;
    for (std::size_t k = 0; k < seq.qps.size(); ++k) {
      const RecordedQp& qq = seq.qps[k];
      OneSided& p = problems[k];
      int q = static_cast<int>(p.bvec.size());
      const auto t0 = std::chrono::steady_clock::now();
      dmat = r_inv[qq.hessian];  // quadprog overwrites its inputs: the copies are part of its cost
      dvec = -qq.f;
      int fddmat = n, fdamat = n, ierr = 1;
      qpgen2(dmat.data(), dvec.data(), &fddmat, &n, sol.data(), lagr.data(), &crval, p.amat.data(), p.bvec.data(),
             &fdamat, &q, &meq, iact.data(), &nact, iter, work.data(), &ierr);
      us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
      iterations += iter[0];
      ++solved;
      if (ierr != 0) ++quadprog_failed;
      if (ierr == 0 && qq.status == qp::SolveStatus::kSolved) {
        ++compared;
        const double difference = (sol - qq.x).cwiseAbs().maxCoeff();
        if (difference > worst_difference) {
          worst_difference = difference;
          auto objective = [&](const Eigen::VectorXd& x) {
            return 0.5 * x.dot(seq.hessians[qq.hessian] * x) + qq.f.dot(x);
          };
          auto violation = [&](const Eigen::VectorXd& x) {
            return std::max({0.0, (p.bvec - p.amat.transpose() * x).maxCoeff()});
          };
          worst_objectives = {objective(qq.x), objective(sol), violation(qq.x), violation(sol)};
        }
      }
    }
  }
  report(state, us, iterations, solved);
  state.counters["compared_qps"] = static_cast<double>(compared);
  state.counters["quadprog_failed"] = static_cast<double>(quadprog_failed);
  state.counters["max_abs_diff_vs_otolith"] = worst_difference;
  state.counters["worst_objective_otolith"] = worst_objectives[0];
  state.counters["worst_objective_quadprog"] = worst_objectives[1];
  state.counters["worst_violation_otolith"] = worst_objectives[2];
  state.counters["worst_violation_quadprog"] = worst_objectives[3];
}
BENCHMARK(BM_ThesisQp_Quadprog)->Unit(benchmark::kMillisecond);

// The whole MPC step (QP built, leg rows re-linearized, solved) on every loop tick; Args: the
// workspace as above, and the MPC's leg_rows (0 violated, the default; 1 all); the thesis profile
// (a QP every 5th tick) and the platform-rate one (every tick).
void mpc_step_bench(benchmark::State& state, const char* name) {
  cueing::CueingContext context;
  context.workspace = workspace_arg(state.range(0));
  const auto motion = vehicle::generate_scenario("thesis-accelerate-lane-change-brake", 100.0);
  std::vector<double> us;
  std::vector<int> active;
  double iterations = 0;
  std::size_t steps = 0;
  for (auto _ : state) {
    mpc::MpcCueing mpc;
    auto overrides = profile(name);
    overrides["leg_rows"].choice = state.range(1) == 0 ? "violated" : "all";
    mpc.configure(context, ParameterValues::resolve(mpc::MpcCueing::specs(), overrides));
    mpc.set_qp_observer([&active](const mpc::QpRecord& q) { active.push_back(q.info.active_constraints); });
    PlatformState cmd;
    for (const VehicleSample& s : motion) {
      const auto t0 = std::chrono::steady_clock::now();
      mpc.update(s, 0.01, cmd);
      us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
      iterations += mpc.statistics().last_iterations;
      ++steps;
    }
    state.counters["variables"] = mpc.variables();
    state.counters["constraint_rows"] = mpc.constraint_rows();
    state.counters["fallback_steps"] = static_cast<double>(mpc.statistics().fallback_steps);
    state.counters["leg_rounds"] = static_cast<double>(mpc.statistics().leg_rounds);
  }
  report(state, us, iterations, steps);
  report_active(state, active);
}
void BM_PlatformRateMpcStep(benchmark::State& state) {
  mpc_step_bench(state, "platform-rate");
}
void BM_ThesisMpcStep(benchmark::State& state) {
  mpc_step_bench(state, "thesis");
}
/// The runs of both MPC step benchmarks: each workspace, with the violated leg rows only and (with a
/// workspace) with all of them; one drive each.
void mpc_step_runs(benchmark::internal::Benchmark* b) {
  b->Args({0, 0})
      ->Args({1, 0})
      ->Args({1, 1})
      ->Args({2, 0})
      ->Args({2, 1})
      ->ArgNames({"workspace", "all_leg_rows"})
      ->Unit(benchmark::kMillisecond)
      ->Iterations(1);
}
BENCHMARK(BM_PlatformRateMpcStep)->Apply(mpc_step_runs);
BENCHMARK(BM_ThesisMpcStep)->Apply(mpc_step_runs);
}  // namespace

BENCHMARK_MAIN();
