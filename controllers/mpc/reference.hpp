// The MPC's reference [T §3.2.3, §4.6]: what the car's driver will feel over the horizon, (ω̂, f̂) at
// t + i·Ts for i = 1..Hp, the car's predicted motion felt through the same linear vestibular model
// from the car driver's present vestibular state (kept at the loop rate). The car's motion ahead:
//   method 1  its specific force and rates held;
//   method 2  the simplified vehicle model (single track) run with its inputs held, its error at
//             the present sample carried as a bias;
//   method 3  the same with the inputs' derivative held;
//   preview   the drive's known future (`otolith eval`; without one, method 1).
// Whatever the method, the car's future from a prediction source (controllers/prediction/: the
// simulator's preview, route memory) takes its share of the reference, the model the rest, at the
// loop rate; with the driver's inputs the model's longitudinal force follows the pedals through
// their lags and its steering the wheel's rate (docs/design/prediction.md).
// With reference_vibration_time_s the prediction of f̂x (with the model: its part the model does not
// explain), f̂z and the roll and pitch rates decays from the present value to its running mean: a
// road's vibration does not persist. At a standstill the car driver's state is replaced by the
// platform driver's (take_platform_state), docs/design/mpc.md.
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <vector>

#include "controllers/lti/sparse_rows.hpp"
#include "controllers/mpc/mpc_settings.hpp"
#include "controllers/prediction/car_future.hpp"

namespace otolith::mpc {

using VestibularState = Eigen::Matrix<double, 15, 1>;  ///< vestibular_plant()'s states
using VestibularInput = Eigen::Matrix<double, 6, 1>;   ///< (f − f_rest, ω)

class FeltReference {
 public:
  /// Discretizes the vestibular model at Ts and at the loop period. Allocates.
  void configure(const vestibular::VestibularParameters& vestibular, const MpcSettings& settings);
  /// The car driver at rest for the present sustained specific force; no history of the inputs.
  void reset(const cueing::CueInput& input);
  /// One loop tick of what the car's driver feels now; false for a non-finite input (nothing changed
  /// that matters: the caller stops).
  bool advance(const cueing::CueInput& input);
  /// The car has just stopped: from now on the car driver's vestibular state is the platform driver's
  /// (the plant's canal and otolith states).
  void take_platform_state(const Eigen::Matrix<double, kStates, 1>& plant);
  /// The reference for the MPC step starting now (`future`: the prediction sources, or null;
  /// `drive`: the known drive for preview, or null; `drive_tick`: the present tick's index into it).
  /// No allocation.
  void build(const cueing::CueInput& input, const prediction::CarFuture* future,
             const std::vector<cueing::CueInput>* drive, long drive_tick);

  /// (ω̂ (3), f̂ (3)) per step, 6·Hp.
  const Eigen::VectorXd& felt() const { return ref_; }
  /// What the same prediction of the car's motion gives the car's driver to feel, (ω̂, f̂) per
  /// step: felt() until the car first stands still; after it (take_platform_state) felt() plus the
  /// free response of the difference between the car driver's own vestibular state and the platform
  /// driver's that replaced it. The yardstick of the prediction report (PredictionStatus), which
  /// compares with what the car's driver feels.
  const Eigen::VectorXd& car_felt() const { return car_offset_active_ ? car_ref_ : ref_; }
  /// The car's angular velocity over each step, 3·Hp (the rate rules' "car rotates" test).
  const Eigen::VectorXd& rates() const { return vehicle_rate_; }
  /// The vestibular state at rest under a sustained input w (the continuous model's equilibrium).
  VestibularState rest_state(const VestibularInput& w) const;

 private:
  void set_step(int step, const VestibularState& state);
  void build_reference(const cueing::CueInput& input, const prediction::CarFuture* future,
                       const std::vector<cueing::CueInput>* drive, long drive_tick);
  void offset_to_car_driver();
  void predict_model(const cueing::CueInput& input, const prediction::CarFuture* future);
  void update_held_mean(const VestibularInput& value);
  void decay_vibration(const VestibularInput& now, int i, VestibularInput& held) const;
  VestibularInput continue_preview(const prediction::PreviewEnd& end, Eigen::Index k, int i) const;

  const MpcSettings* settings_ = nullptr;
  Eigen::Matrix<double, 15, 15> a_c_;
  Eigen::Matrix<double, 15, 6> b_c_;
  // At Ts and at the loop period by their nonzeros (one small block per channel): the references'
  // hundreds of steps per MPC step (platform-rate) multiply mostly zeros otherwise.
  lti::SparseRows a_ts_rows_, b_ts_rows_, a_dt_rows_, b_dt_rows_, c_rows_;
  Eigen::VectorXd ref_, vehicle_rate_;
  Eigen::Matrix<double, 6, Eigen::Dynamic> model_w_;   // the model's input per MPC step (held over it)
  Eigen::Matrix<double, 6, Eigen::Dynamic> source_w_;  // the sources' per loop tick over the horizon
  std::vector<double> pedal_change_;                   // the pedal model's Δa_x per MPC step
  VestibularState felt_state_;                         // the car driver's, at the loop rate
  VestibularState felt_before_;                        // … at the start of the present tick
  VestibularState car_state_, car_before_;             // the car driver's, never replaced
  Eigen::VectorXd car_ref_;                            // car_felt() after a standstill
  bool car_offset_active_ = false;
  VestibularInput input_;  // (f − f_rest, ω) at the head, last tick
  vehicle::BicycleInputs last_inputs_;
  bool have_last_inputs_ = false;
  VestibularInput held_mean_ = VestibularInput::Zero();
  VestibularInput vib_now_ = VestibularInput::Zero();  // what decay_vibration decays, this step
  bool have_held_mean_ = false;
};

}  // namespace otolith::mpc
