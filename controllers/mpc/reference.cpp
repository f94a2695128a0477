#include "controllers/mpc/reference.hpp"

#include <algorithm>
#include <cmath>

#include "controllers/lti/discretize.hpp"

namespace otolith::mpc {
namespace {

// x ← A x + B w, A and B by their nonzeros.
void vest_step(const lti::SparseRows& a, const lti::SparseRows& b, const VestibularInput& w, VestibularState& x) {
  VestibularState next;
  a.multiply(x, next);
  b.multiply_add(1.0, w, next);
  x = next;
}

}  // namespace

void FeltReference::configure(const vestibular::VestibularParameters& vestibular, const MpcSettings& s) {
  settings_ = &s;
  const lti::StateSpaceMatrices vest = vestibular_plant(vestibular);
  a_c_ = vest.a;
  b_c_ = vest.b;
  const auto vest_ts = lti::discretize_zoh(vest, s.ts);
  const auto vest_dt = lti::discretize_zoh(vest, s.dt);
  a_ts_rows_.assign(Eigen::Matrix<double, 15, 15>(vest_ts.a));
  b_ts_rows_.assign(Eigen::Matrix<double, 15, 6>(vest_ts.b));
  a_dt_rows_.assign(Eigen::Matrix<double, 15, 15>(vest_dt.a));
  b_dt_rows_.assign(Eigen::Matrix<double, 15, 6>(vest_dt.b));
  c_rows_.assign(Eigen::Matrix<double, 6, 15>(vest.c));
  ref_ = Eigen::VectorXd::Zero(6 * s.hp);
  car_ref_ = Eigen::VectorXd::Zero(6 * s.hp);
  vehicle_rate_ = Eigen::VectorXd::Zero(3 * s.hp);
  model_w_ = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, s.hp);
  source_w_ = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, static_cast<Eigen::Index>(s.hp) * s.steps_per_mpc);
  pedal_change_.assign(static_cast<std::size_t>(s.hp), 0.0);
}

VestibularState FeltReference::rest_state(const VestibularInput& w) const {
  return -a_c_.fullPivLu().solve(b_c_ * w);
}

void FeltReference::reset(const cueing::CueInput& input) {
  input_ << input.specific_force + Eigen::Vector3d(0.0, 0.0, kGravity), Eigen::Vector3d::Zero();
  felt_state_ = rest_state(input_);
  felt_before_ = felt_state_;
  car_state_ = car_before_ = felt_state_;
  car_offset_active_ = false;
  input_.tail<3>() = input.angular_velocity;
  have_last_inputs_ = false;
  have_held_mean_ = false;
}

bool FeltReference::advance(const cueing::CueInput& input) {
  input_ << input.specific_force + Eigen::Vector3d(0.0, 0.0, kGravity), input.angular_velocity;
  if (!input_.allFinite()) return false;
  felt_before_ = felt_state_;
  vest_step(a_dt_rows_, b_dt_rows_, input_, felt_state_);
  car_before_ = car_state_;
  vest_step(a_dt_rows_, b_dt_rows_, input_, car_state_);
  return true;
}

void FeltReference::take_platform_state(const Eigen::Matrix<double, kStates, 1>& plant) {
  for (int axis = 0; axis < 3; ++axis) {
    felt_before_.segment<2>(2 * axis) = plant.segment<2>(x::kOtoliths + 2 * axis);
    felt_before_.segment<3>(6 + 3 * axis) = plant.segment<3>(x::kCanals + 3 * axis);
  }
  felt_state_ = felt_before_;
  vest_step(a_dt_rows_, b_dt_rows_, input_, felt_state_);
}

void FeltReference::set_step(int step, const VestibularState& state) {
  // The vestibular model's outputs are (f̂, ω̂); the MPC's felt outputs are (ω̂, f̂).
  VestibularInput felt;
  c_rows_.multiply(state, felt);  // = C · state
  ref_.segment<3>(6 * step) = felt.tail<3>();
  ref_.segment<3>(6 * step + 3) = felt.head<3>();
}

// Reference step i (0-based) is the vehicle's felt signal at t + (i+1)·Ts, t the start of the present
// tick (the plant's state is the platform's at t).
void FeltReference::build(const cueing::CueInput& input, const prediction::CarFuture* future,
                          const std::vector<cueing::CueInput>* drive, long drive_tick) {
  build_reference(input, future, drive, drive_tick);
  offset_to_car_driver();
}

// car_felt(): the reference plus C·A_Ts^(i+1)·d at step i, d the car driver's state less the one
// the reference started from (the model is linear: the same inputs from two states differ by the
// free response of their difference). d is zero until a standstill replaced the reference's state.
void FeltReference::offset_to_car_driver() {
  VestibularState d = car_before_ - felt_before_;
  car_offset_active_ = d.lpNorm<Eigen::Infinity>() > 1e-12;
  if (!car_offset_active_) return;
  VestibularInput felt;
  for (int i = 0; i < settings_->hp; ++i) {
    VestibularState next;
    a_ts_rows_.multiply(d, next);
    d = next;
    c_rows_.multiply(d, felt);  // (f̂, ω̂); the reference's steps are (ω̂, f̂)
    car_ref_.segment<3>(6 * i) = ref_.segment<3>(6 * i) + felt.tail<3>();
    car_ref_.segment<3>(6 * i + 3) = ref_.segment<3>(6 * i + 3) + felt.head<3>();
  }
}

void FeltReference::build_reference(const cueing::CueInput& input, const prediction::CarFuture* future,
                                    const std::vector<cueing::CueInput>* drive, long drive_tick) {
  const MpcSettings& s = *settings_;
  VestibularState x = felt_before_;
  if (s.reference_method == ReferenceMethod::kPreview && drive != nullptr && !drive->empty()) {
    // Preview: the drive's known future, at the loop rate, through the same vestibular model.
    const std::vector<cueing::CueInput>& d = *drive;
    const long last = static_cast<long>(d.size()) - 1;
    long k = drive_tick;
    VestibularInput w;
    for (int i = 0; i < s.hp; ++i) {
      for (int t = 0; t < s.steps_per_mpc; ++t, ++k) {
        const cueing::CueInput& in = d[static_cast<std::size_t>(std::min(k, last))];
        w << in.specific_force + Eigen::Vector3d(0.0, 0.0, kGravity), in.angular_velocity;
        vest_step(a_dt_rows_, b_dt_rows_, w, x);
        vehicle_rate_.segment<3>(3 * i) = in.angular_velocity;  // the rate over the step
      }
      set_step(i, x);
    }
    return;
  }
  predict_model(input, future);
  const double source = future != nullptr ? future->source_weight() : 0.0;
  if (source <= 0.0) {
    // The model alone: its input held over each MPC step.
    for (int i = 0; i < s.hp; ++i) {
      const VestibularInput w = model_w_.col(i);
      vest_step(a_ts_rows_, b_ts_rows_, w, x);
      set_step(i, x);
      vehicle_rate_.segment<3>(3 * i) = w.tail<3>();
    }
    return;
  }
  // The sources' share at the loop rate (their futures vary within a step), the model's the rest;
  // beyond the preview's end its share continues from its last point with the model.
  const prediction::PreviewEnd end = future->fill(input_, source_w_, held_mean_, s.mean_gain_dt);
  const double model = 1.0 - source;
  Eigen::Index k = 0;
  for (int i = 0; i < s.hp; ++i) {
    VestibularInput w;
    for (int t = 0; t < s.steps_per_mpc; ++t, ++k) {
      w = source_w_.col(k) + model * model_w_.col(i);
      if (k >= end.column) w += end.weight * continue_preview(end, k, i);
      vest_step(a_dt_rows_, b_dt_rows_, w, x);
    }
    set_step(i, x);
    vehicle_rate_.segment<3>(3 * i) = w.tail<3>();  // the rate at the step's end
  }
}

// The preview's continuation at loop tick k (in MPC step i) beyond its end, what the model predicts
// from its last point L at τ_e as from a present sample: f_x, f_y and the yaw rate L plus the
// change the model predicts from τ_e on (the pedals' lag, the single-track model's a_x, a_y, r:
// model_w_ less its vibration decay), f_z and the roll and pitch rates decaying from L to the
// model's running mean at τ_e (PreviewEnd::mean) with reference_vibration_time_s. Was: L held.
// f_x decays the same way from L to PreviewEnd::force_x_held, the car's acceleration there plus
// gravity's share at its pitch: on a rough road the head's f_x is mostly the pitch acceleration
// times the head's height (±1 m/s² on bumpy-road, where the car's is ±0.08), and a short preview's
// last sample of it held made the prediction beyond the end 8× worse than the model's own
// (docs/results/prediction.md#a-short-previews-end). Not to the 1 s running mean of f_x, as f_z:
// that is a launch's or a brake's force ending (full-throttle, 0.25 s preview: gap −0.87).
VestibularInput FeltReference::continue_preview(const prediction::PreviewEnd& end, Eigen::Index k, int i) const {
  const MpcSettings& s = *settings_;
  const int from = std::min<int>(static_cast<int>(end.column / s.steps_per_mpc), s.hp - 1);
  auto trend = [&](int c, int step) {
    double v = model_w_(c, step);
    if (c == 0) v -= (vib_now_(0) - held_mean_(0)) * s.vibration_keep[static_cast<std::size_t>(step)];
    return v;
  };
  VestibularInput w = end.last;
  for (int c : {0, 1, 5}) w(c) += trend(c, i) - trend(c, from);
  const double ahead = static_cast<double>(k) * s.dt - end.tau;
  const double keep = s.vibration_time_s > 0.0 ? std::exp(-ahead / s.vibration_time_s) : 1.0;
  for (int c : {2, 3, 4}) w(c) = end.mean(c) + (end.last(c) - end.mean(c)) * keep;
  w(0) += (end.force_x_held - end.last(0)) * (1.0 - keep);
  return w;
}

// The model's input for each MPC step (model_w_): method 1 holds the present, methods 2 and 3 run
// the simplified vehicle model; with the driver's inputs (the pedal model's share) the longitudinal
// acceleration follows the pedals and the model's steering the wheel's rate.
void FeltReference::predict_model(const cueing::CueInput& input, const prediction::CarFuture* future) {
  const MpcSettings& s = *settings_;
  VestibularInput w = input_;
  const double pedals = future != nullptr ? future->pedal_weight() : 0.0;
  if (pedals > 0.0)
    future->pedals().acceleration_change(w(0), std::max(0.0, input.velocity.x()), s.ts, s.hp, pedal_change_.data());
  auto longitudinal = [&](int i, VestibularInput& v) {
    if (pedals > 0.0) v(0) += pedals * pedal_change_[static_cast<std::size_t>(i)];
  };
  if (s.reference_method == ReferenceMethod::kHeld || s.reference_method == ReferenceMethod::kPreview) {
    // Method 1: the vehicle's specific force and rates held over the horizon (f_x, f_z and the roll
    // and pitch rates decaying to their running mean with reference_vibration_time_s).
    const VestibularInput now = w;
    update_held_mean(now);
    vib_now_ = now;
    for (int i = 0; i < s.hp; ++i) {
      decay_vibration(now, i, w);
      VestibularInput v = w;
      longitudinal(i, v);
      model_w_.col(i) = v;
    }
    return;
  }
  // Methods 2 and 3: the simplified vehicle model predicts a_x, a_y and the yaw rate; its error at
  // the present sample is carried as a constant bias (it also covers the head offset).
  vehicle::BicycleState car{std::max(0.0, input.velocity.x()), input.velocity.y(), input.angular_velocity.z()};
  vehicle::BicycleInputs in{input.steering_angle, input.longitudinal_force_front, input.longitudinal_force_rear};
  vehicle::BicycleInputs rate{0.0, 0.0, 0.0};
  if (s.reference_method == ReferenceMethod::kModelRamped && have_last_inputs_) {
    rate.steering_rad = (in.steering_rad - last_inputs_.steering_rad) / s.ts;
    rate.force_front_n = (in.force_front_n - last_inputs_.force_front_n) / s.ts;
    rate.force_rear_n = (in.force_rear_n - last_inputs_.force_rear_n) / s.ts;
  }
  last_inputs_ = in;
  have_last_inputs_ = true;
  const vehicle::BicycleMotion now = vehicle::bicycle_motion(s.bicycle, car, in);
  const double bias_x = w(0) - now.ax, bias_y = w(1) - now.ay, bias_r = w(5) - now.yaw_rate;
  // What the model does not explain: the bias of its three signals, the other three whole.
  VestibularInput unexplained = w;
  unexplained(0) = bias_x;
  unexplained(1) = bias_y;
  unexplained(5) = bias_r;
  update_held_mean(unexplained);
  vib_now_ = unexplained;
  VestibularInput held = unexplained;
  // The model is stepped every `stride` MPC steps (about 0.05 s: one step for the thesis profile,
  // five for platform-rate) and its a_x, a_y, yaw rate interpolated linearly in between: its
  // modes are slower than that and the profile's 200 steps would cost a tenth of its step.
  const int stride = s.bicycle_stride;
  Eigen::Vector3d from(now.ax, now.ay, now.yaw_rate), to = from;
  for (int i = 0; i < s.hp; ++i) {
    const int phase = i % stride;
    decay_vibration(unexplained, i, held);
    if (phase == 0 && i > 0) from = to;
    if (phase == 0) {
      vehicle::BicycleInputs at = in;
      const double ahead = s.ts * (i + stride);
      at.steering_rad += rate.steering_rad * s.ts * (i + stride);
      if (pedals > 0.0) at.steering_rad += pedals * future->pedals().steering_change(ahead);
      at.force_front_n += rate.force_front_n * s.ts * (i + stride);
      at.force_rear_n += rate.force_rear_n * s.ts * (i + stride);
      car = vehicle::bicycle_step(s.bicycle, car, at, stride * s.ts, 1);  // (as many substeps as its modes need)
      const vehicle::BicycleMotion m = vehicle::bicycle_motion(s.bicycle, car, at);
      to << m.ax, m.ay, m.yaw_rate;
    }
    if (i > 0) {
      const Eigen::Vector3d v = from + (to - from) * (static_cast<double>(phase) / stride);
      w = held;
      w(0) += v(0);
      w(1) += v(1);
      w(5) += v(2);
    }
    VestibularInput u = w;
    longitudinal(i, u);
    model_w_.col(i) = u;
  }
}

// The running mean of what the prediction holds, one update per MPC step (it starts at the value).
void FeltReference::update_held_mean(const VestibularInput& value) {
  if (!have_held_mean_) {
    held_mean_ = value;
    have_held_mean_ = true;
    return;
  }
  held_mean_ += (value - held_mean_) * settings_->mean_gain;
}

// Step i's held value of f_x, f_z and the roll and pitch rates (w's 0, 2, 3, 4): the running mean
// plus the present deviation from it, decayed (reference_vibration_time_s). The single-track model
// has neither pitch nor heave, so what a rough road shakes shows there and is held whole otherwise;
// the lateral force and the yaw rate (and, with the model, its bias there) are held: decaying them
// too made the prediction of a car without steering and tire forces (ROS 2, the game bridge) worse.
void FeltReference::decay_vibration(const VestibularInput& now, int i, VestibularInput& held) const {
  const double keep = settings_->vibration_keep[static_cast<std::size_t>(i)];
  if (keep == 1.0) return;  // (held: exactly)
  for (int c : {0, 2, 3, 4}) held(c) = held_mean_(c) + (now(c) - held_mean_(c)) * keep;
}

}  // namespace otolith::mpc
