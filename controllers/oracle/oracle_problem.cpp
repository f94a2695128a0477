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
  for (const Triplet& t : hessian)
    quadratic += (t.row == t.col ? 0.5 : 1.0) * t.value * z(t.row) * z(t.col);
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

OraclePlant make_plant(const vestibular::VestibularParameters& vestibular, const Vec3& r,
                       double sample_time_s) {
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
    const lti::StateSpaceMatrices canal = vestibular::canal_state_space(vestibular.canal[static_cast<std::size_t>(axis)]);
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
    const lti::StateSpaceMatrices oto = vestibular::otolith_state_space(vestibular.otolith[static_cast<std::size_t>(axis)]);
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
}  // namespace

OracleProblem build_problem(const std::vector<VehicleSample>& drive, double loop_period_s,
                            const platform::WorkspaceLimits& limits,
                            const vestibular::VestibularParameters& vestibular,
                            const OracleSettings& s) {
  if (drive.empty()) throw std::invalid_argument("oracle: the drive is empty");
  if (!(loop_period_s > 0.0)) throw std::invalid_argument("oracle: loop period must be > 0");
  const double ratio = s.sample_time_s / loop_period_s;
  const long steps = std::lround(ratio);
  if (steps < 1 || std::abs(ratio - static_cast<double>(steps)) > 1e-9 * ratio)
    throw std::invalid_argument("oracle: sample_time_s (" + std::to_string(s.sample_time_s) +
                                " s) must be an integer multiple of the loop period (" +
                                std::to_string(loop_period_s) + " s)");
  if (!(s.margin >= 0.0 && s.margin < 0.5)) throw std::invalid_argument("oracle: margin must be in [0, 0.5)");
  if (!(s.braking_fraction > 0.0)) throw std::invalid_argument("oracle: braking_fraction must be > 0");
  if (s.braking_segments < 1) throw std::invalid_argument("oracle: braking_segments must be >= 1");
  if (!(s.rotation_felt_fraction >= 0.0 && s.rotation_felt_fraction <= 1.0))
    throw std::invalid_argument("oracle: rotation_felt_fraction must be in [0, 1]");
  if (!(s.vertical_tilt_fraction >= 0.0 && s.vertical_tilt_fraction <= 1.0))
    throw std::invalid_argument("oracle: vertical_tilt_fraction must be in [0, 1]");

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

  // The vehicle's felt signals at the loop rate through the evaluator's linear model (the output
  // at sample i reflects the samples before it, held), read at the nodes t_j = j·Ts.
  p.thresholds.resize(6);
  for (int c = 0; c < 3; ++c) {
    p.thresholds(c) = vestibular.otolith[static_cast<std::size_t>(c)].threshold_m_s2;
    p.thresholds(3 + c) = vestibular.canal[static_cast<std::size_t>(c)].threshold_rad_s;
  }
  p.reference = Eigen::MatrixXd::Zero(6, N + 1);
  Eigen::MatrixXd car_rotation(3, N * M + 1);  // the car's felt rates at every loop tick
  {
    vestibular::VestibularSystem felt(vestibular, loop_period_s, false);
    for (int i = 0; i <= N * M; ++i) {
      const VehicleSample& v = drive[static_cast<std::size_t>(std::min(i, K - 1))];
      const vestibular::Sensation y = felt.step(v.specific_force, v.angular_velocity);
      car_rotation.col(i) = y.angular_velocity;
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
  struct Shrunk { double p_min, p_max, v, a; };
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
  for (int i = 0; i < nx; ++i) qp.lower(OracleProblem::state_index(0, i)) = qp.upper(OracleProblem::state_index(0, i)) = 0.0;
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
  // Dynamics: x_{j+1} − A x_j − B u_j = 0.
  for (int j = 0; j < N; ++j)
    for (int r = 0; r < nx; ++r) {
      const int g = add_row(0.0, 0.0);
      qp.jacobian.push_back({g, OracleProblem::state_index(j + 1, r), 1.0});
      for (int c = 0; c < nx; ++c)
        if (std::abs(p.plant.a(r, c)) > kZero) qp.jacobian.push_back({g, OracleProblem::state_index(j, c), -p.plant.a(r, c)});
      for (int c = 0; c < nu; ++c)
        if (std::abs(p.plant.b(r, c)) > kZero) qp.jacobian.push_back({g, OracleProblem::input_index(j, c), -p.plant.b(r, c)});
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
        s.braking_fraction * (1.0 - s.margin) * limits.dof[static_cast<std::size_t>(d)].acceleration, s.braking_segments);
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
  // per tick; within interval j the state at τ = q·dt is A(τ) x_j + B(τ) u_j, exactly): the platform's
  // felt rate on each canal axis within ±f·threshold where the car's is under the threshold (a
  // rotation the car does not make must not be felt), and not below −f·threshold on the other side
  // of the car's where the car's is perceived (none of the wrong sign); over-rendering a perceived
  // rotation is not a false cue.
  if (s.rotation_felt_fraction > 0.0) {
    std::vector<Eigen::MatrixXd> ca(static_cast<std::size_t>(M)), cb(static_cast<std::size_t>(M));
    for (int q = 1; q < M; ++q) {
      lti::StateSpaceMatrices sub;
      sub.a = p.plant.a_continuous;
      sub.b = p.plant.b_continuous;
      sub.c = p.plant.c;
      sub.d = Eigen::MatrixXd::Zero(p.plant.c.rows(), nu);
      const lti::StateSpaceMatrices d = lti::discretize_zoh(sub, q * loop_period_s);
      ca[static_cast<std::size_t>(q)] = p.plant.c.bottomRows(3) * d.a;
      cb[static_cast<std::size_t>(q)] = p.plant.c.bottomRows(3) * d.b;
    }
    for (int j = 0; j < N; ++j)
      for (int q = 1; q <= M; ++q)
        for (int axis = 0; axis < 3; ++axis) {
          const double threshold = p.thresholds(3 + axis);
          const double car = car_rotation(axis, j * M + q);
          const double bound = s.rotation_felt_fraction * threshold;
          double lo = -bound, hi = bound;
          if (car > threshold) hi = SparseQp::kInfinity;
          if (car < -threshold) lo = -SparseQp::kInfinity;
          const int g = add_row(lo, hi);
          if (q == M) {
            for (int c = 0; c < nx; ++c)
              if (std::abs(p.plant.c(3 + axis, c)) > 0.0)
                qp.jacobian.push_back({g, OracleProblem::state_index(j + 1, c), p.plant.c(3 + axis, c)});
            continue;
          }
          const Eigen::MatrixXd& a = ca[static_cast<std::size_t>(q)];
          const Eigen::MatrixXd& b = cb[static_cast<std::size_t>(q)];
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

std::vector<PlatformState> interpolate_plan(const OracleProblem& p, const Eigen::VectorXd& z,
                                            std::size_t count) {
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
