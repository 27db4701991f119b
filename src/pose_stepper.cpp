// The PoseStepper: the Stepper of the 6-DOF chart primitive, mapped to poses (pose_stepper.hpp).
#include "aldmp/pose_stepper.hpp"

#include <cmath>
#include <string>

#include "aldmp/error.hpp"
#include "aldmp/quaternion.hpp"

namespace aldmp {
namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;

// The chart is singular on the spheres |r| = 2 pi m, m >= 1 (r_dot is not determined by omega).
constexpr double kSingularMargin = 1e-3;
constexpr double kUnitTolerance = 1e-6;

void check_bound(double value, const char* name) {
  if (!(value >= 0.0) || !std::isfinite(value)) {
    throw Error(std::string("pose stepper options: ") + name + " must be >= 0 and finite, got " +
                std::to_string(value));
  }
}

// The chart's per-DOF bounds: the options' scalars per axis, the chart primitive's own peaks
// where they are 0 (read from a Stepper made without bounds).
StepperOptions chart_options(const PosePrimitive& primitive, const PoseStepperOptions& options) {
  if (options.stepper.velocity_bound.size() != 0 ||
      options.stepper.acceleration_bound.size() != 0) {
    throw Error(
        "pose stepper options: stepper.velocity_bound and stepper.acceleration_bound must be empty "
        "(set linear_/angular_velocity_bound and linear_/angular_acceleration_bound)");
  }
  check_bound(options.linear_velocity_bound, "linear_velocity_bound");
  check_bound(options.linear_acceleration_bound, "linear_acceleration_bound");
  check_bound(options.angular_velocity_bound, "angular_velocity_bound");
  check_bound(options.angular_acceleration_bound, "angular_acceleration_bound");
  StepperOptions result = options.stepper;
  result.spatial_dofs = 3;  // similarity scaling turns and scales the position only
  const double given[4] = {options.linear_velocity_bound, options.angular_velocity_bound,
                           options.linear_acceleration_bound, options.angular_acceleration_bound};
  if (given[0] == 0.0 && given[1] == 0.0 && given[2] == 0.0 && given[3] == 0.0) return result;
  const Stepper probe(primitive.chart_primitive(), options.stepper);
  result.velocity_bound = probe.peak_velocity();
  result.acceleration_bound = probe.peak_acceleration();
  for (int j = 0; j < 6; ++j) {
    const int group = j < 3 ? 0 : 1;
    if (given[group] > 0.0) result.velocity_bound[j] = given[group];
    if (given[2 + group] > 0.0) result.acceleration_bound[j] = given[2 + group];
  }
  // The Stepper wants positive bounds: a DOF that never moves keeps a tiny one (it floors them).
  const double v_floor = 1e-9 * std::max(1.0, result.velocity_bound.maxCoeff());
  const double a_floor = 1e-9 * std::max(1.0, result.acceleration_bound.maxCoeff());
  result.velocity_bound = result.velocity_bound.cwiseMax(v_floor);
  result.acceleration_bound = result.acceleration_bound.cwiseMax(a_floor);
  return result;
}

}  // namespace

struct PoseStepper::Impl {
  Impl(PosePrimitive p, PoseStepperOptions o)
      : primitive(std::move(p)),
        options(std::move(o)),
        stepper(primitive.chart_primitive(), chart_options(primitive, options)),
        chart(stepper.make_setpoint()),
        reference(primitive.chart_reference()) {
    chart.position = primitive.chart_primitive().data().start;
    chart.velocity.setZero();
    chart.acceleration.setZero();
  }

  Vector6d published_position() const { return chart.position; }

  // The chart coordinates of a pose: of the rotation vectors r_hat (theta + 2 pi k) of its
  // rotation (either quaternion sign, every turn k), the one nearest `near` (the current r), so
  // that a pose equal to the published one maps to the published chart point however far the
  // motion has turned. Refused within kSingularMargin of a sphere |r| = 2 pi m, m >= 1, where
  // the chart is singular.
  CommandResult to_chart(const Pose& pose, const Eigen::Vector3d& near,
                         Vector6d& out) const noexcept {
    if (!pose.position.allFinite() || !pose.orientation.coeffs().allFinite())
      return CommandResult::kNonFinite;
    const double norm = pose.orientation.norm();
    if (!(std::abs(norm - 1.0) <= kUnitTolerance)) return CommandResult::kOutOfRange;
    const Eigen::Quaterniond q(pose.orientation.coeffs() / norm);
    Eigen::Vector3d r = 2.0 * quaternion_log(q * reference.conjugate());  // |r| in [0, 2 pi]
    const double theta = r.norm();
    if (theta > 0.0) {
      const Eigen::Vector3d axis = r / theta;
      const double turns = std::round((axis.dot(near) - theta) / (2.0 * M_PI));
      r = axis * (theta + 2.0 * M_PI * turns);
    }
    const double radius = r.norm();
    const double nearest_sphere = 2.0 * M_PI * std::round(radius / (2.0 * M_PI));
    if (nearest_sphere > 0.0 && std::abs(radius - nearest_sphere) < kSingularMargin)
      return CommandResult::kOutOfRange;
    out.head<3>() = pose.position;
    out.tail<3>() = r;
    return CommandResult::kAccepted;
  }

  // `command` with the chart point of `pose` (nearest the published one), or the refusal.
  template <typename Command>
  CommandResult with_chart_point(const Pose& pose, Command command) const noexcept {
    Vector6d point;
    const CommandResult result = to_chart(pose, chart.position.tail<3>(), point);
    return result == CommandResult::kAccepted ? command(point.data()) : result;
  }

  // The chart velocity at chart position `at` for the given (or the current) world velocities.
  CommandResult chart_velocity(const Vector6d& at, const Eigen::Vector3d* linear,
                               const Eigen::Vector3d* angular, Vector6d& out) const noexcept {
    const Vector6d current_velocity = chart.velocity;
    const Eigen::Vector3d r = chart.position.tail<3>();
    const Eigen::Vector3d v = linear ? *linear : Eigen::Vector3d(current_velocity.head<3>());
    const Eigen::Vector3d omega =
        angular ? *angular : Eigen::Vector3d(so3_left_jacobian(r) * current_velocity.tail<3>());
    if (!v.allFinite() || !omega.allFinite()) return CommandResult::kNonFinite;
    out.head<3>() = v;
    out.tail<3>() = so3_left_jacobian_inverse(at.tail<3>()) * omega;
    if (!out.allFinite()) return CommandResult::kOutOfRange;
    return CommandResult::kAccepted;
  }

  // The chart acceleration at chart point `at` moving with chart velocity `rate` for the given
  // (or the current) world accelerations: r_ddot = J^-1 (omega_dot - J_dot r_dot) (P4).
  CommandResult chart_acceleration(const Vector6d& at, const Vector6d& rate,
                                   const Eigen::Vector3d* linear, const Eigen::Vector3d* angular,
                                   Vector6d& out) const noexcept {
    const Eigen::Vector3d r = chart.position.tail<3>();
    const Eigen::Vector3d r_dot = chart.velocity.tail<3>();
    const Eigen::Vector3d a = linear ? *linear : Eigen::Vector3d(chart.acceleration.head<3>());
    const Eigen::Vector3d alpha =
        angular ? *angular
                : Eigen::Vector3d(so3_left_jacobian(r) * chart.acceleration.tail<3>() +
                                  so3_left_jacobian_rate(r, r_dot) * r_dot);
    if (!a.allFinite() || !alpha.allFinite()) return CommandResult::kNonFinite;
    const Eigen::Vector3d new_r = at.tail<3>(), new_rate = rate.tail<3>();
    out.head<3>() = a;
    out.tail<3>() = so3_left_jacobian_inverse(new_r) *
                    (alpha - so3_left_jacobian_rate(new_r, new_rate) * new_rate);
    if (!out.allFinite()) return CommandResult::kOutOfRange;
    return CommandResult::kAccepted;
  }

  PosePrimitive primitive;
  PoseStepperOptions options;
  Stepper stepper;
  Setpoint chart;  // the last chart setpoint (published state)
  Eigen::Quaterniond reference;
};

PoseStepper::PoseStepper(PosePrimitive primitive, PoseStepperOptions options)
    : impl_(std::make_unique<Impl>(std::move(primitive), std::move(options))) {}

PoseStepper::~PoseStepper() = default;

const PosePrimitive& PoseStepper::primitive() const noexcept { return impl_->primitive; }
const PoseStepperOptions& PoseStepper::options() const noexcept { return impl_->options; }
const Stepper& PoseStepper::chart_stepper() const noexcept { return impl_->stepper; }
const Setpoint& PoseStepper::chart_setpoint() const noexcept { return impl_->chart; }
MotionState PoseStepper::state() const noexcept { return impl_->stepper.state(); }
double PoseStepper::time() const noexcept { return impl_->stepper.time(); }

CommandResult PoseStepper::start(const Pose* from, const Eigen::Vector3d* linear_velocity,
                                 const Eigen::Vector3d* angular_velocity, const Pose* goal,
                                 const Eigen::Vector3d* linear_acceleration,
                                 const Eigen::Vector3d* angular_acceleration) noexcept {
  Impl& m = *impl_;
  Vector6d chart_goal;
  if (!from && !linear_velocity && !angular_velocity && !linear_acceleration &&
      !angular_acceleration) {
    // the Stepper's own "keep"
    if (!goal) return m.stepper.start(nullptr, nullptr, nullptr);
    return m.with_chart_point(
        *goal, [&](const double* point) { return m.stepper.start(nullptr, nullptr, point); });
  }
  Vector6d position = m.published_position();
  if (from) {
    const CommandResult result = m.to_chart(*from, position.tail<3>(), position);
    if (result != CommandResult::kAccepted) return result;
  }
  Vector6d velocity;
  CommandResult result = m.chart_velocity(position, linear_velocity, angular_velocity, velocity);
  if (result != CommandResult::kAccepted) return result;
  if (goal) {
    result = m.to_chart(*goal, position.tail<3>(), chart_goal);
    if (result != CommandResult::kAccepted) return result;
  }
  Vector6d acceleration;
  const bool accelerations = linear_acceleration || angular_acceleration;
  if (accelerations) {
    result = m.chart_acceleration(position, velocity, linear_acceleration, angular_acceleration,
                                  acceleration);
    if (result != CommandResult::kAccepted) return result;
  }
  return m.stepper.start(position.data(), velocity.data(), goal ? chart_goal.data() : nullptr,
                         accelerations ? acceleration.data() : nullptr);
}

CommandResult PoseStepper::set_goal(const Pose& goal) noexcept {
  Stepper& stepper = impl_->stepper;
  return impl_->with_chart_point(goal,
                                 [&](const double* point) { return stepper.set_goal(point); });
}

CommandResult PoseStepper::set_speed_scale(double scale) noexcept {
  return impl_->stepper.set_speed_scale(scale);
}
CommandResult PoseStepper::pause() noexcept { return impl_->stepper.pause(); }
CommandResult PoseStepper::resume() noexcept { return impl_->stepper.resume(); }
CommandResult PoseStepper::stop() noexcept { return impl_->stepper.stop(); }
CommandResult PoseStepper::seek_phase(double phase) noexcept {
  return impl_->stepper.seek_phase(phase);
}
CommandResult PoseStepper::seek_arc_length(double arc_length) noexcept {
  return impl_->stepper.seek_arc_length(arc_length);
}
CommandResult PoseStepper::set_speed_cap(double cap) noexcept {
  return impl_->stepper.set_speed_cap(cap);
}

CommandResult PoseStepper::reset_state(const Pose& measured, const Eigen::Vector3d* linear_velocity,
                                       const Eigen::Vector3d* angular_velocity) noexcept {
  Impl& m = *impl_;
  Vector6d position;
  CommandResult result = m.to_chart(measured, m.chart.position.tail<3>(), position);
  if (result != CommandResult::kAccepted) return result;
  Vector6d velocity;
  result = m.chart_velocity(position, linear_velocity, angular_velocity, velocity);
  if (result != CommandResult::kAccepted) return result;
  return m.stepper.reset_state(position.data(), velocity.data());
}

CommandResult PoseStepper::hold(const Pose& pose) noexcept {
  Stepper& stepper = impl_->stepper;
  return impl_->with_chart_point(pose, [&](const double* point) { return stepper.hold(point); });
}

StepResult PoseStepper::step(PoseSetpoint& out) noexcept {
  Impl& m = *impl_;
  const StepResult result = m.stepper.step(m.chart);
  if (result == StepResult::kBadSetpoint) return result;
  const Setpoint& c = m.chart;
  out.time = c.time;
  out.tick = c.tick;
  out.state = c.state;
  out.phase = c.phase;
  out.arc_length = c.arc_length;
  out.arc_speed = c.arc_speed;
  out.speed_scale = c.speed_scale;
  out.speed_scale_rate = c.speed_scale_rate;
  const Eigen::Vector3d r = c.position.tail<3>();
  const Eigen::Vector3d r_dot = c.velocity.tail<3>();
  const Eigen::Vector3d r_ddot = c.acceleration.tail<3>();
  out.position = c.position.head<3>();
  out.linear_velocity = c.velocity.head<3>();
  out.linear_acceleration = c.acceleration.head<3>();
  out.orientation = quaternion_exp(0.5 * r) * m.reference;
  out.orientation.coeffs() /= out.orientation.norm();  // round-off guard
  const Eigen::Matrix3d jacobian = so3_left_jacobian(r);
  out.angular_velocity = jacobian * r_dot;
  out.angular_acceleration = jacobian * r_ddot + so3_left_jacobian_rate(r, r_dot) * r_dot;
  return result;
}

}  // namespace aldmp
