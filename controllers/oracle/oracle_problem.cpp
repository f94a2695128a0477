#include "controllers/oracle/oracle_problem.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "controllers/lti/discretize.hpp"
#include "controllers/platform/safety_limiter.hpp"

namespace otolith::oracle {

double SparseQp::objective(const Eigen::VectorXd& z) const {
  double quadratic = 0.0;
  for (const Triplet& t : hessian) quadratic += (t.row == t.col ? 0.5 : 1.0) * t.value * z(t.row) * z(t.col);
  return quadratic + linear.dot(z) + constant;
}

Eigen::VectorXd SparseQp::gradient(const Eigen::VectorXd& z) const {
  Eigen::VectorXd g = linear;
  for (const Triplet& t : hessian) {
    g(t.row) += t.value * z(t.col);
    if (t.row != t.col) g(t.col) += t.value * z(t.row);
  }
  return g;
}

Eigen::VectorXd SparseQp::constraint_values(const Eigen::VectorXd& z) const {
  Eigen::VectorXd g = Eigen::VectorXd::Zero(constraints);
  for (const Triplet& t : jacobian) g(t.row) += t.value * z(t.col);
  return g;
}

OraclePlant make_plant(const vestibular::VestibularParameters& vestibular, const Vec3& r, double sample_time_s) {
  constexpr int n = OraclePlant::kStates, m = OraclePlant::kInputs;
  lti::StateSpaceMatrices sys;
  sys.a = Eigen::MatrixXd::Zero(n, n);
  sys.b = Eigen::MatrixXd::Zero(n, m);
  sys.c = Eigen::MatrixXd::Zero(OraclePlant::kOutputs, n);
  sys.d = Eigen::MatrixXd::Zero(OraclePlant::kOutputs, m);
  for (int d = 0; d < 6; ++d) {
    sys.a(OraclePlant::position(d), OraclePlant::velocity(d)) = 1.0;
    sys.b(OraclePlant::velocity(d), d) = 1.0;
  }
  // Canals: driven by the total Euler rates (small angles: ω ≈ β̇).
  for (int axis = 0; axis < 3; ++axis) {
    const lti::StateSpaceMatrices canal =
        vestibular::canal_state_space(vestibular.canal[static_cast<std::size_t>(axis)]);
    if (canal.a.rows() != 3 || canal.d.norm() != 0.0)
      throw std::invalid_argument("oracle: the canal model must be strictly proper with 3 states");
    const int s = 12 + 3 * axis;
    sys.a.block(s, s, 3, 3) = canal.a;
    sys.a.block(s, OraclePlant::velocity(3 + axis), 3, 1) = canal.b;
    sys.c.block(3 + axis, s, 1, 3) = canal.c;
  }
  // Otoliths: f = (a_x + gθ, a_y − gφ, a_z) + β̈ × r (the z otolith sees the deviation from 1 g).
  // Rows: which states (angles) and inputs (accelerations) make up f_axis.
  Eigen::Matrix<double, 3, n> f_state = Eigen::Matrix<double, 3, n>::Zero();
  Eigen::Matrix<double, 3, m> f_input = Eigen::Matrix<double, 3, m>::Zero();
  f_input(0, 0) = f_input(1, 1) = f_input(2, 2) = 1.0;
  f_state(0, OraclePlant::position(4)) = kGravity;   // + gθ
  f_state(1, OraclePlant::position(3)) = -kGravity;  // − gφ
  // ω̇ × r with ω̇ = (u3, u4, u5): (ω̇_y r_z − ω̇_z r_y, ω̇_z r_x − ω̇_x r_z, ω̇_x r_y − ω̇_y r_x).
  f_input(0, 4) += r.z();
  f_input(0, 5) -= r.y();
  f_input(1, 5) += r.x();
  f_input(1, 3) -= r.z();
  f_input(2, 3) += r.y();
  f_input(2, 4) -= r.x();
  for (int axis = 0; axis < 3; ++axis) {
    const lti::StateSpaceMatrices oto =
        vestibular::otolith_state_space(vestibular.otolith[static_cast<std::size_t>(axis)]);
    if (oto.a.rows() != 2 || oto.d.norm() != 0.0)
      throw std::invalid_argument("oracle: the otolith model must be strictly proper with 2 states");
    const int s = 21 + 2 * axis;
    sys.a.block(s, s, 2, 2) = oto.a;
    sys.a.block(s, 0, 2, n) += oto.b * f_state.row(axis);
    sys.b.block(s, 0, 2, m) += oto.b * f_input.row(axis);
    sys.c.block(axis, s, 1, 2) = oto.c;
  }
  OraclePlant plant;
  plant.a_continuous = sys.a;
  plant.b_continuous = sys.b;
  const lti::StateSpaceMatrices discrete = lti::discretize_zoh(sys, sample_time_s);
  plant.a = discrete.a;
  plant.b = discrete.b;
  plant.c = sys.c;
  plant.sample_time_s = sample_time_s;
  return plant;
}

double OracleProblem::model_felt_mean_square(const Eigen::VectorXd& z) const {
  double sum = 0.0;
  for (int j = 1; j <= nodes; ++j) {
    const Eigen::VectorXd x = z.segment(state_index(j, 0), OraclePlant::kStates);
    const Eigen::VectorXd e = (plant.c * x - reference.col(j)).cwiseQuotient(thresholds);
    sum += e.squaredNorm();
  }
  return sum / (6.0 * nodes);
}

namespace {
// Entries this small in the discrete matrices are rounding noise of the exponential.
constexpr double kZero = 1e-15;

// The rotational part of the plant: the Euler angles' double integrators and the three canals, a
// closed subsystem (nothing else drives the canals). Sub-state (p_φ, p_θ, p_ψ, v_φ, v_θ, v_ψ, canal x
// ×3, canal y ×3, canal z ×3), inputs (u_φ, u_θ, u_ψ, 1); kSubState maps it to the plant's state.
constexpr std::array<int, 15> kSubState = {OraclePlant::position(3),
                                           OraclePlant::position(4),
                                           OraclePlant::position(5),
                                           OraclePlant::velocity(3),
                                           OraclePlant::velocity(4),
                                           OraclePlant::velocity(5),
                                           12,
                                           13,
                                           14,
                                           15,
                                           16,
                                           17,
                                           18,
                                           19,
                                           20};
struct CanalRows {  // x_canal(t_j + q·dt) = state·s_j + input·u_j + constant
  Eigen::Matrix<double, 9, 15> state;
  Eigen::Matrix<double, 9, 3> input;
  Eigen::Matrix<double, 9, 1> constant;
};

// The canals as the evaluator runs them: at the loop rate, each tick's body rate (from the
// platform's state at the tick's start) held over the tick (vestibular::VestibularSystem, exact
// ZOH of the canal), and the angles' double integrators exact in between. The body rates are
// linearised about ref = (φ₀, θ₀, φ̇₀, θ̇₀, ψ̇₀), held over the QP interval: ω ≈ R(β₀)·β̇ + J·(β − β₀),
// J = ∂(R(β)·β̇₀)/∂(φ, θ) (R does not depend on ψ). About rest (ref = 0: R = I, J = 0), the canals
// on the Euler rates. (The continuous plant's canals, driven by the rate between the ticks too,
// differ from the evaluator's by up to ~dt/2 of the rate's change: 0.3 °/s at the slalom's roll
// accelerations, over the rules oracle's 10 % margin.)
class RotationPlant {
 public:
  RotationPlant(const vestibular::VestibularParameters& v, double dt, int ticks) : dt_(dt), ticks_(ticks) {
    for (std::size_t a = 0; a < 3; ++a) {
      const lti::StateSpaceMatrices d = lti::discretize_zoh(vestibular::canal_state_space(v.canal[a]), dt);
      if (d.a.rows() != 3) throw std::invalid_argument("oracle: the canal model must have 3 states");
      ad_[a] = d.a;
      bd_[a] = d.b;
    }
  }
  /// out[q], q = 1..ticks: the canal states q ticks into an interval.
  void rows(const Eigen::Matrix<double, 5, 1>& ref, std::vector<CanalRows>& out) const {
    const double cphi = std::cos(ref(0)), sphi = std::sin(ref(0)), cth = std::cos(ref(1)), sth = std::sin(ref(1));
    const double dth = ref(3), dpsi = ref(4);
    Eigen::Matrix3d r;  // ω = R·β̇ (frames::euler_rate_to_body_rate)
    r << 1.0, 0.0, -sth, 0.0, cphi, sphi * cth, 0.0, -sphi, cphi * cth;
    Eigen::Matrix<double, 3, 2> jac;                          // ∂(R·β̇₀)/∂(φ, θ)
    jac << 0.0, -cth * dpsi,                                  //
        -sphi * dth + cphi * cth * dpsi, -sphi * sth * dpsi,  //
        -cphi * dth - sphi * cth * dpsi, -cphi * sth * dpsi;
    const Eigen::Vector3d offset = -jac * ref.head<2>();  // the affine part, −J·β₀
    // One tick: S⁺ = F·S + G·(u, 1) on the sub-state S = (p, v, canals).
    Eigen::Matrix<double, 15, 15> f = Eigen::Matrix<double, 15, 15>::Identity();
    Eigen::Matrix<double, 15, 4> g = Eigen::Matrix<double, 15, 4>::Zero();
    for (int k = 0; k < 3; ++k) {
      f(k, 3 + k) = dt_;
      g(k, k) = 0.5 * dt_ * dt_;
      g(3 + k, k) = dt_;
    }
    for (std::size_t a = 0; a < 3; ++a) {
      const int s = 6 + 3 * static_cast<int>(a);
      const auto ai = static_cast<Eigen::Index>(a);
      f.block<3, 3>(s, s) = ad_[a];
      for (int k = 0; k < 3; ++k) f.block<3, 1>(s, 3 + k) = bd_[a] * r(ai, k);
      for (int m = 0; m < 2; ++m) f.block<3, 1>(s, m) = bd_[a] * jac(ai, m);
      g.block<3, 1>(s, 3) = bd_[a] * offset(ai);
    }
    out.resize(static_cast<std::size_t>(ticks_) + 1);
    Eigen::Matrix<double, 15, 15> phi = Eigen::Matrix<double, 15, 15>::Identity();
    Eigen::Matrix<double, 15, 4> gamma = Eigen::Matrix<double, 15, 4>::Zero();
    for (int q = 1; q <= ticks_; ++q) {
      gamma = (f * gamma + g).eval();
      phi = (f * phi).eval();
      CanalRows& o = out[static_cast<std::size_t>(q)];
      o.state = phi.bottomRows<9>();
      o.input = gamma.bottomRows<9>().leftCols<3>();
      o.constant = gamma.bottomRows<9>().col(3);
    }
  }

 private:
  double dt_;
  int ticks_;
  std::array<Eigen::Matrix3d, 3> ad_{};
  std::array<Eigen::Vector3d, 3> bd_{};
};
}  // namespace

std::vector<Eigen::Matrix<double, 5, 1>> rotation_reference(const OracleProblem& p, const Eigen::VectorXd& z) {
  std::vector<Eigen::Matrix<double, 5, 1>> ref(static_cast<std::size_t>(p.nodes));
  const double h = p.plant.sample_time_s;
  for (int j = 0; j < p.nodes; ++j) {
    Eigen::Matrix<double, 5, 1>& r = ref[static_cast<std::size_t>(j)];
    for (int d = 3; d < 6; ++d) {
      const double pos = z(OracleProblem::state_index(j, OraclePlant::position(d)));
      const double vel = z(OracleProblem::state_index(j, OraclePlant::velocity(d)));
      const double acc = z(OracleProblem::input_index(j, d));
      if (d < 5) r(d - 3) = pos + 0.5 * h * vel + 0.125 * h * h * acc;  // the middle of the arc
      r(d - 1) = vel + 0.5 * h * acc;
    }
  }
  return ref;
}

OracleProblem build_problem(const std::vector<VehicleSample>& drive, double loop_period_s,
                            const platform::WorkspaceLimits& limits, const vestibular::VestibularParameters& vestibular,
                            const OracleSettings& s, const std::vector<Eigen::Matrix<double, 5, 1>>* linearise_about) {
  if (drive.empty()) throw std::invalid_argument("oracle: the drive is empty");
  if (!(loop_period_s > 0.0)) throw std::invalid_argument("oracle: loop period must be > 0");
  const double ratio = s.sample_time_s / loop_period_s;
  const long steps = std::lround(ratio);
  if (steps < 1 || std::abs(ratio - static_cast<double>(steps)) > 1e-9 * ratio)
    throw std::invalid_argument("oracle: sample_time_s (" + std::to_string(s.sample_time_s) +
                                " s) must be an integer multiple of the loop period (" + std::to_string(loop_period_s) +
                                " s)");
  if (!(s.margin >= 0.0 && s.margin < 0.5)) throw std::invalid_argument("oracle: margin must be in [0, 0.5)");
  if (!(s.braking_fraction > 0.0)) throw std::invalid_argument("oracle: braking_fraction must be > 0");
  if (s.braking_segments < 1) throw std::invalid_argument("oracle: braking_segments must be >= 1");
  if (!(s.rotation_felt_fraction >= 0.0 && s.rotation_felt_fraction <= 1.0))
    throw std::invalid_argument("oracle: rotation_felt_fraction must be in [0, 1]");
  if (!(s.vertical_tilt_fraction >= 0.0 && s.vertical_tilt_fraction <= 1.0))
    throw std::invalid_argument("oracle: vertical_tilt_fraction must be in [0, 1]");
  if (!(s.force_felt_fraction >= 0.0 && s.force_felt_fraction <= 1.0))
    throw std::invalid_argument("oracle: force_felt_fraction must be in [0, 1]");

  OracleProblem p;
  p.loop_period_s = loop_period_s;
  p.steps_per_node = static_cast<int>(steps);
  const int M = p.steps_per_node;
  const int K = static_cast<int>(drive.size());
  // Commands k = 0..K−1 are the states at (k+1)·dt. The plan is at rest at node N, no later than
  // the drive's last command (t = K·dt); the commands after N·M·dt (fewer than M) are rest.
  const int N = std::max(1, K / M);
  p.nodes = N;
  const double ts = static_cast<double>(M) * loop_period_s;
  p.plant = make_plant(vestibular, s.head_offset_m, ts);
  constexpr int nx = OraclePlant::kStates, nu = OraclePlant::kInputs, nb = OracleProblem::kBlock;
  p.linearised = linearise_about != nullptr && !linearise_about->empty();
  if (p.linearised && static_cast<int>(linearise_about->size()) != N)
    throw std::invalid_argument("oracle: the rotation reference has " + std::to_string(linearise_about->size()) +
                                " intervals, the problem " + std::to_string(N));
  // The canal rows of each interval (the evaluator's tick-sampled canals): about rest the same for
  // every interval, computed once.
  const RotationPlant rotation(vestibular, loop_period_s, M);
  std::vector<CanalRows> canal_rows;
  if (!p.linearised) rotation.rows(Eigen::Matrix<double, 5, 1>::Zero(), canal_rows);
  auto canal_rows_of = [&](int j) -> const std::vector<CanalRows>& {
    if (p.linearised) rotation.rows((*linearise_about)[static_cast<std::size_t>(j)], canal_rows);
    return canal_rows;
  };
  {
    std::vector<CanalRows> at_rest;
    rotation.rows(Eigen::Matrix<double, 5, 1>::Zero(), at_rest);
    const CanalRows& c = at_rest[static_cast<std::size_t>(M)];
    p.a = p.plant.a;
    p.b = p.plant.b;
    p.a.middleRows(12, 9).setZero();
    p.b.middleRows(12, 9).setZero();
    for (int i = 0; i < 9; ++i) {
      for (int k = 0; k < 15; ++k) p.a(12 + i, kSubState[static_cast<std::size_t>(k)]) = c.state(i, k);
      for (int k = 0; k < 3; ++k) p.b(12 + i, 3 + k) = c.input(i, k);
    }
  }

  // The vehicle's felt signals at the loop rate through the evaluator's linear model (the output
  // at sample i reflects the samples before it, held), read at the nodes t_j = j·Ts.
  p.thresholds.resize(6);
  for (int c = 0; c < 3; ++c) {
    p.thresholds(c) = vestibular.otolith[static_cast<std::size_t>(c)].threshold_m_s2;
    p.thresholds(3 + c) = vestibular.canal[static_cast<std::size_t>(c)].threshold_rad_s;
  }
  p.reference = Eigen::MatrixXd::Zero(6, N + 1);
  Eigen::MatrixXd car_rotation(3, N * M + 1);  // the car's felt rates at every loop tick
  Eigen::MatrixXd car_force(3, N * M + 1);     // … and specific forces
  {
    vestibular::VestibularSystem felt(vestibular, loop_period_s, false);
    for (int i = 0; i <= N * M; ++i) {
      const VehicleSample& v = drive[static_cast<std::size_t>(std::min(i, K - 1))];
      const vestibular::Sensation y = felt.step(v.specific_force, v.angular_velocity);
      car_rotation.col(i) = y.angular_velocity;
      car_force.col(i) = y.specific_force;
      if (i % M == 0) {
        p.reference.col(i / M).head<3>() = y.specific_force;
        p.reference.col(i / M).tail<3>() = y.angular_velocity;
      }
    }
  }

  SparseQp& qp = p.qp;
  qp.variables = nb * N + nx;
  qp.linear = Eigen::VectorXd::Zero(qp.variables);
  qp.lower = Eigen::VectorXd::Constant(qp.variables, -SparseQp::kInfinity);
  qp.upper = Eigen::VectorXd::Constant(qp.variables, SparseQp::kInfinity);

  // Limits, shrunk by the margin.
  struct Shrunk {
    double p_min, p_max, v, a;
  };
  std::array<Shrunk, 6> lim{};
  for (int d = 0; d < 6; ++d) {
    const platform::DofLimits& l = limits.dof[static_cast<std::size_t>(d)];
    lim[static_cast<std::size_t>(d)] = {l.position_min + s.margin * std::abs(l.position_min),
                                        l.position_max - s.margin * std::abs(l.position_max),
                                        l.velocity * (1.0 - s.margin), l.acceleration * (1.0 - s.margin)};
  }

  // Objective: (1/(6N)) Σ_j Σ_c ((C_c x_j − r_cj)/thr_c)² + (ρ/(6N)) Σ_j Σ_i (u_ij/a_max,i)².
  const double scale = 1.0 / (6.0 * N);
  Eigen::MatrixXd w_out = Eigen::MatrixXd::Zero(6, 6);
  for (int c = 0; c < 6; ++c) w_out(c, c) = 1.0 / (p.thresholds(c) * p.thresholds(c));
  const Eigen::MatrixXd h_node = 2.0 * scale * p.plant.c.transpose() * w_out * p.plant.c;  // 27×27
  for (int j = 1; j <= N; ++j) {
    const int base = OracleProblem::state_index(j, 0);
    for (int r = 0; r < nx; ++r)
      for (int c = 0; c <= r; ++c)
        if (std::abs(h_node(r, c)) > 0.0) qp.hessian.push_back({base + r, base + c, h_node(r, c)});
    const Eigen::VectorXd ref = p.reference.col(j);
    qp.linear.segment(base, nx) += -2.0 * scale * p.plant.c.transpose() * w_out * ref;
    qp.constant += scale * ref.dot(w_out * ref);
  }
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < nu; ++i) {
      const double a_max = limits.dof[static_cast<std::size_t>(i)].acceleration;
      const double h = 2.0 * scale * s.regularization / (a_max * a_max);
      if (h > 0.0) qp.hessian.push_back({OracleProblem::input_index(j, i), OracleProblem::input_index(j, i), h});
    }

  // Variable bounds: rest at nodes 0 (everything) and N (platform), the workspace between.
  for (int i = 0; i < nx; ++i)
    qp.lower(OracleProblem::state_index(0, i)) = qp.upper(OracleProblem::state_index(0, i)) = 0.0;
  for (int j = 1; j <= N; ++j)
    for (int d = 0; d < 6; ++d) {
      const Shrunk& l = lim[static_cast<std::size_t>(d)];
      const int ip = OracleProblem::state_index(j, OraclePlant::position(d));
      const int iv = OracleProblem::state_index(j, OraclePlant::velocity(d));
      qp.lower(ip) = j == N ? 0.0 : l.p_min;
      qp.upper(ip) = j == N ? 0.0 : l.p_max;
      qp.lower(iv) = j == N ? 0.0 : -l.v;
      qp.upper(iv) = j == N ? 0.0 : l.v;
    }
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < nu; ++i) {
      qp.lower(OracleProblem::input_index(j, i)) = -lim[static_cast<std::size_t>(i)].a;
      qp.upper(OracleProblem::input_index(j, i)) = lim[static_cast<std::size_t>(i)].a;
    }

  std::vector<double> gl, gu;
  int row = 0;
  auto add_row = [&](double lo, double hi) {
    gl.push_back(lo);
    gu.push_back(hi);
    return row++;
  };
  // Dynamics: x_{j+1} − A x_j − B u_j = 0; the canal rows are the tick-sampled canals' (RotationPlant),
  // linearised each interval's own (the affine part of the body rates on the right-hand side).
  for (int j = 0; j < N; ++j) {
    const CanalRows& canal = canal_rows_of(j)[static_cast<std::size_t>(M)];
    for (int r = 0; r < nx; ++r) {
      if (p.linearised && r >= 12 && r < 21) {
        const int i = r - 12;
        const int g = add_row(canal.constant(i), canal.constant(i));
        qp.jacobian.push_back({g, OracleProblem::state_index(j + 1, r), 1.0});
        for (int c = 0; c < 15; ++c)
          if (std::abs(canal.state(i, c)) > kZero)
            qp.jacobian.push_back(
                {g, OracleProblem::state_index(j, kSubState[static_cast<std::size_t>(c)]), -canal.state(i, c)});
        for (int c = 0; c < 3; ++c)
          if (std::abs(canal.input(i, c)) > kZero)
            qp.jacobian.push_back({g, OracleProblem::input_index(j, 3 + c), -canal.input(i, c)});
        continue;
      }
      const int g = add_row(0.0, 0.0);
      qp.jacobian.push_back({g, OracleProblem::state_index(j + 1, r), 1.0});
      for (int c = 0; c < nx; ++c)
        if (std::abs(p.a(r, c)) > kZero) qp.jacobian.push_back({g, OracleProblem::state_index(j, c), -p.a(r, c)});
      for (int c = 0; c < nu; ++c)
        if (std::abs(p.b(r, c)) > kZero) qp.jacobian.push_back({g, OracleProblem::input_index(j, c), -p.b(r, c)});
    }
  }
  // Positions between nodes: on [t_j, t_j+1] the position is a quadratic whose Bézier points are
  // p_j, p_j + v_j·Ts/2, p_j+1; bounding the middle one bounds the whole arc (convex hull).
  for (int j = 0; j < N; ++j)
    for (int d = 0; d < 6; ++d) {
      const Shrunk& l = lim[static_cast<std::size_t>(d)];
      const int g = add_row(l.p_min, l.p_max);
      qp.jacobian.push_back({g, OracleProblem::state_index(j, OraclePlant::position(d)), 1.0});
      qp.jacobian.push_back({g, OracleProblem::state_index(j, OraclePlant::velocity(d)), 0.5 * ts});
    }
  // The safety limiter's braking envelope (safety_limiter.cpp): at every loop tick the velocity
  // towards a bound must allow stopping with b·a_max from the farthest point the tick can reach,
  // v_(k+1) ≤ √(2·b·a_max·(p_max − p_k − v_k·dt − ½a_max·dt²)). Sufficient: v² ≤ 2·b'·a_max·(P − p)
  // at all times with P = p_max' − a_max·dt²; between nodes the envelope's margin only shrinks
  // where the arc accelerates towards the bound, i.e. it is smallest at a node or at the arc's
  // turning point (bounded by the Bézier rows). The parabola v = √(2·b'·a·d), d the distance to P,
  // is replaced by its secants between d_i = d_stop·(i/m)² (velocities v_max·i/m): inside it
  // (platform::braking_secants).
  std::array<std::vector<platform::BrakingSecant>, 6> secants;
  for (int d = 0; d < 6; ++d)
    secants[static_cast<std::size_t>(d)] = platform::braking_secants(
        lim[static_cast<std::size_t>(d)].v,
        s.braking_fraction * (1.0 - s.margin) * limits.dof[static_cast<std::size_t>(d)].acceleration,
        s.braking_segments);
  for (int j = 1; j < N; ++j)
    for (int d = 0; d < 6; ++d) {
      const Shrunk& l = lim[static_cast<std::size_t>(d)];
      const double a_max = limits.dof[static_cast<std::size_t>(d)].acceleration;
      const double reach = a_max * loop_period_s * loop_period_s;
      const double top = l.p_max - reach, bottom = l.p_min + reach;
      const int ip = OracleProblem::state_index(j, OraclePlant::position(d));
      const int iv = OracleProblem::state_index(j, OraclePlant::velocity(d));
      for (const platform::BrakingSecant& c : secants[static_cast<std::size_t>(d)]) {
        const double d0 = c.d0, v0 = c.v0, slope = c.slope;
        // Towards p_max: v ≤ v0 + slope·(top − p − d0)  ⇔  v + slope·p ≤ v0 + slope·(top − d0).
        int g = add_row(-SparseQp::kInfinity, v0 + slope * (top - d0));
        qp.jacobian.push_back({g, iv, 1.0});
        qp.jacobian.push_back({g, ip, slope});
        // Towards p_min: −v ≤ v0 + slope·(p − bottom − d0)  ⇔  −v − slope·p ≤ v0 − slope·(bottom + d0).
        g = add_row(-SparseQp::kInfinity, v0 - slope * (bottom + d0));
        qp.jacobian.push_back({g, iv, -1.0});
        qp.jacobian.push_back({g, ip, -slope});
      }
    }
  // Felt rotation (rotation_felt_fraction > 0), at every loop tick (the evaluator counts false cues
  // per tick; within interval j the canals q ticks in are RotationPlant's rows, exactly): the platform's
  // felt rate on each canal axis within ±f·threshold where the car's is under the threshold (a
  // rotation the car does not make must not be felt), and not below −f·threshold on the other side
  // of the car's where the car's is perceived (none of the wrong sign); over-rendering a perceived
  // rotation is not a false cue.
  if (s.rotation_felt_fraction > 0.0) {
    for (int j = 0; j < N; ++j) {
      const std::vector<CanalRows>& rows = canal_rows_of(j);
      for (int q = 1; q <= M; ++q)
        for (int axis = 0; axis < 3; ++axis) {
          const double threshold = p.thresholds(3 + axis);
          const double car = car_rotation(axis, j * M + q);
          const double bound = s.rotation_felt_fraction * threshold;
          double lo = -bound, hi = bound;
          if (car > threshold) hi = SparseQp::kInfinity;
          if (car < -threshold) lo = -SparseQp::kInfinity;
          const Eigen::Matrix<double, 1, 3> c_axis = p.plant.c.block(3 + axis, 12 + 3 * axis, 1, 3);
          if (q == M) {  // the node's own canal states
            const int g = add_row(lo, hi);
            for (int c = 0; c < 3; ++c)
              qp.jacobian.push_back({g, OracleProblem::state_index(j + 1, 12 + 3 * axis + c), c_axis(c)});
            continue;
          }
          // felt = C_axis·(state·s_j + input·u_j + constant): the constant moves to the bounds.
          const CanalRows& canal = rows[static_cast<std::size_t>(q)];
          const Eigen::Matrix<double, 1, 15> a = c_axis * canal.state.middleRows<3>(3 * axis);
          const Eigen::Matrix<double, 1, 3> b = c_axis * canal.input.middleRows<3>(3 * axis);
          const double offset = c_axis.dot(canal.constant.segment<3>(3 * axis));
          const int g =
              add_row(lo <= -SparseQp::kInfinity ? lo : lo - offset, hi >= SparseQp::kInfinity ? hi : hi - offset);
          for (int c = 0; c < 15; ++c)
            if (std::abs(a(c)) > kZero)
              qp.jacobian.push_back({g, OracleProblem::state_index(j, kSubState[static_cast<std::size_t>(c)]), a(c)});
          for (int c = 0; c < 3; ++c)
            if (std::abs(b(c)) > kZero) qp.jacobian.push_back({g, OracleProblem::input_index(j, 3 + c), b(c)});
        }
    }
  }
  // Felt specific force (force_felt_fraction > 0), at every loop tick, the same rule on the
  // otoliths: within ±f·threshold where the car's is under it, not below −f·threshold on the other
  // side of the car's where the car's is perceived. The otoliths do not depend on the canals, so the
  // state q ticks into interval j is the continuous plant's exact ZOH over q·dt, A_q·x_j + B_q·u_j,
  // whatever the canals' linearisation.
  if (s.force_felt_fraction > 0.0) {
    // The felt force q ticks into an interval, C_f·A(q·dt) and C_f·B(q·dt) (3 × states, 3 × inputs),
    // the same for every interval.
    const Eigen::MatrixXd c_force = p.plant.c.topRows(3);
    std::vector<Eigen::MatrixXd> felt_state(static_cast<std::size_t>(M)), felt_input(static_cast<std::size_t>(M));
    for (int q = 1; q < M; ++q) {
      lti::StateSpaceMatrices sys;
      sys.a = p.plant.a_continuous;
      sys.b = p.plant.b_continuous;
      sys.c = p.plant.c;
      sys.d = Eigen::MatrixXd::Zero(p.plant.c.rows(), nu);
      const lti::StateSpaceMatrices d = lti::discretize_zoh(sys, q * loop_period_s);
      felt_state[static_cast<std::size_t>(q)] = c_force * d.a;
      felt_input[static_cast<std::size_t>(q)] = c_force * d.b;
    }
    for (int j = 0; j < N; ++j)
      for (int q = 1; q <= M; ++q)
        for (int axis = 0; axis < 3; ++axis) {
          const double threshold = p.thresholds(axis);
          const double car = car_force(axis, j * M + q);
          const double bound = s.force_felt_fraction * threshold;
          double lo = -bound, hi = bound;
          if (car > threshold) hi = SparseQp::kInfinity;
          if (car < -threshold) lo = -SparseQp::kInfinity;
          const int g = add_row(lo, hi);
          if (q == M) {  // the node's own otolith states
            for (int c = 0; c < nx; ++c)
              if (std::abs(c_force(axis, c)) > kZero)
                qp.jacobian.push_back({g, OracleProblem::state_index(j + 1, c), c_force(axis, c)});
            continue;
          }
          const Eigen::MatrixXd& a = felt_state[static_cast<std::size_t>(q)];
          const Eigen::MatrixXd& b = felt_input[static_cast<std::size_t>(q)];
          for (int c = 0; c < nx; ++c)
            if (std::abs(a(axis, c)) > kZero) qp.jacobian.push_back({g, OracleProblem::state_index(j, c), a(axis, c)});
          for (int c = 0; c < nu; ++c)
            if (std::abs(b(axis, c)) > kZero) qp.jacobian.push_back({g, OracleProblem::input_index(j, c), b(axis, c)});
        }
  }
  // Combined tilt (vertical_tilt_fraction > 0, as the MPC's, mpc_cueing.cpp): (φ, θ) inside the
  // octagon with its vertices on the circle of radius r, g(1 − cos r) = fraction · threshold_z, on
  // the axes (faces at 22.5° + k·45°, apothem r·cos 22.5°). At the nodes and at each arc's middle
  // Bézier point (the octagon is convex: the arc stays inside).
  if (s.vertical_tilt_fraction > 0.0) {
    const double felt = s.vertical_tilt_fraction * vestibular.otolith[2].threshold_m_s2;
    const double face = std::acos(1.0 - felt / kGravity) * std::cos(M_PI / 8.0);
    const int roll = OraclePlant::position(3), pitch = OraclePlant::position(4);
    const int roll_rate = OraclePlant::velocity(3), pitch_rate = OraclePlant::velocity(4);
    for (int j = 0; j < N; ++j)
      for (int k = 0; k < 4; ++k) {
        const double angle = M_PI / 8.0 + k * M_PI / 4.0, cr = std::cos(angle), cp = std::sin(angle);
        if (j > 0) {
          const int g = add_row(-face, face);
          qp.jacobian.push_back({g, OracleProblem::state_index(j, roll), cr});
          qp.jacobian.push_back({g, OracleProblem::state_index(j, pitch), cp});
        }
        const int g = add_row(-face, face);
        qp.jacobian.push_back({g, OracleProblem::state_index(j, roll), cr});
        qp.jacobian.push_back({g, OracleProblem::state_index(j, roll_rate), cr * 0.5 * ts});
        qp.jacobian.push_back({g, OracleProblem::state_index(j, pitch), cp});
        qp.jacobian.push_back({g, OracleProblem::state_index(j, pitch_rate), cp * 0.5 * ts});
      }
  }
  qp.constraints = row;
  qp.constraint_lower = Eigen::Map<Eigen::VectorXd>(gl.data(), static_cast<Eigen::Index>(gl.size()));
  qp.constraint_upper = Eigen::Map<Eigen::VectorXd>(gu.data(), static_cast<Eigen::Index>(gu.size()));
  return p;
}

std::vector<PlatformState> interpolate_plan(const OracleProblem& p, const Eigen::VectorXd& z, std::size_t count) {
  std::vector<PlatformState> plan(count);
  const int M = p.steps_per_node;
  const double dt = p.loop_period_s;
  for (std::size_t k = 0; k < count; ++k) {
    const int j = static_cast<int>(k) / M;  // the loop interval [k·dt, (k+1)·dt] lies in QP interval j
    if (j >= p.nodes) continue;             // after the plan: neutral rest
    const double tau = static_cast<double>(static_cast<int>(k) - j * M + 1) * dt;
    PlatformState& c = plan[k];
    for (int d = 0; d < 6; ++d) {
      const double p0 = z(OracleProblem::state_index(j, OraclePlant::position(d)));
      const double v0 = z(OracleProblem::state_index(j, OraclePlant::velocity(d)));
      const double a = z(OracleProblem::input_index(j, d));
      c.pose(d) = p0 + v0 * tau + 0.5 * a * tau * tau;
      c.velocity(d) = v0 + a * tau;
      c.acceleration(d) = a;
    }
  }
  return plan;
}

}  // namespace otolith::oracle
