#include "aldmp/primitive.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "aldmp/envelope.hpp"
#include "aldmp/error.hpp"

namespace aldmp {

std::string_view to_string(Kind kind) { return kind == Kind::kAlDmp ? "al-dmp" : "dmp"; }
std::string_view to_string(ForcingScaling scaling) {
  switch (scaling) {
    case ForcingScaling::kFixed: return "fixed";
    case ForcingScaling::kGoalOffset: return "goal-offset";
    case ForcingScaling::kSimilarity: return "similarity";
  }
  return "fixed";
}
std::string_view to_string(Timing timing) {
  return timing == Timing::kTimePhase ? "time-phase" : "arc-phase";
}
std::optional<Timing> parse_timing(std::string_view text) {
  if (text == "time-phase") return Timing::kTimePhase;
  if (text == "arc-phase") return Timing::kArcPhase;
  return std::nullopt;
}
std::optional<Kind> parse_kind(std::string_view text) {
  if (text == "al-dmp") return Kind::kAlDmp;
  if (text == "dmp") return Kind::kDmp;
  return std::nullopt;
}
std::optional<ForcingScaling> parse_scaling(std::string_view text) {
  if (text == "fixed") return ForcingScaling::kFixed;
  if (text == "goal-offset") return ForcingScaling::kGoalOffset;
  if (text == "similarity") return ForcingScaling::kSimilarity;
  return std::nullopt;
}

bool PrimitiveData::operator==(const PrimitiveData& o) const {
  const auto same = [](const auto& a, const auto& b) {
    return a.rows() == b.rows() && a.cols() == b.cols() && a == b;
  };
  return name == o.name && kind == o.kind && gains == o.gains && scaling == o.scaling &&
         same(centers, o.centers) && same(widths, o.widths) && same(start, o.start) &&
         same(goal, o.goal) && duration == o.duration && same(weights, o.weights) &&
         length == o.length && timing == o.timing && same(metric, o.metric) &&
         same(start_tangent, o.start_tangent) && speed_reference == o.speed_reference &&
         same(speed_weights, o.speed_weights) && accel_reference == o.accel_reference &&
         same(accel_weights, o.accel_weights);
}

namespace {

template <typename Derived>
void require_finite(const Eigen::DenseBase<Derived>& values, const char* field) {
  for (Eigen::Index r = 0; r < values.rows(); ++r) {
    for (Eigen::Index c = 0; c < values.cols(); ++c) {
      if (!std::isfinite(values(r, c))) {
        std::ostringstream message;
        message << "primitive: " << field << " has a non-finite value (" << values(r, c)
                << ") at index " << (values.cols() == 1 ? r : r * values.cols() + c);
        throw Error(message.str());
      }
    }
  }
}

void require_size(Eigen::Index size, Eigen::Index expected, const char* field) {
  if (size != expected) {
    throw Error("primitive: " + std::string(field) + " has " + std::to_string(size) +
                " values, expected " + std::to_string(expected));
  }
}

void require_positive(double value, const char* field) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    std::ostringstream message;
    message << "primitive: " << field << " must be positive and finite, got " << value;
    throw Error(message.str());
  }
}

// A name is what commands and setpoints carry: at most 255 bytes of valid UTF-8 without
// control characters (a NUL could never be addressed by an LCM string; invalid bytes would
// not survive a YAML round trip).
void require_name(const std::string& name) {
  if (name.size() > 255) {
    throw Error("primitive: name has " + std::to_string(name.size()) + " bytes, at most 255");
  }
  for (std::size_t i = 0; i < name.size();) {
    const auto c = static_cast<unsigned char>(name[i]);
    std::size_t extra = 0;
    if (c < 0x20 || c == 0x7f) {
      throw Error("primitive: name has a control character (byte " + std::to_string(c) + ") at " +
                  std::to_string(i));
    } else if (c < 0x80) {
      extra = 0;
    } else if ((c & 0xe0) == 0xc0 && c >= 0xc2) {
      extra = 1;
    } else if ((c & 0xf0) == 0xe0) {
      extra = 2;
    } else if ((c & 0xf8) == 0xf0 && c <= 0xf4) {
      extra = 3;
    } else {
      throw Error("primitive: name is not valid UTF-8 (byte " + std::to_string(c) + " at " +
                  std::to_string(i) + ")");
    }
    if (i + extra >= name.size()) {
      throw Error("primitive: name is not valid UTF-8 (truncated sequence at " + std::to_string(i) +
                  ")");
    }
    for (std::size_t k = 1; k <= extra; ++k) {
      if ((static_cast<unsigned char>(name[i + k]) & 0xc0) != 0x80) {
        throw Error("primitive: name is not valid UTF-8 (byte " +
                    std::to_string(static_cast<unsigned char>(name[i + k])) + " at " +
                    std::to_string(i + k) + ")");
      }
    }
    i += extra + 1;
  }
}

PrimitiveData validated(PrimitiveData d) {
  require_name(d.name);
  require_positive(d.gains.alpha_z, "gains.alpha_z");
  require_positive(d.gains.beta_z, "gains.beta_z");
  require_positive(d.gains.alpha_x, "gains.alpha_x");
  require_positive(d.duration, "duration");
  const Eigen::Index dofs = d.start.size();
  if (dofs < 1) throw Error("primitive: start is empty (at least one degree of freedom)");
  if (dofs > kMaxDofs) {
    throw Error("primitive: start has " + std::to_string(dofs) + " degrees of freedom, at most " +
                std::to_string(kMaxDofs));
  }
  require_size(d.goal.size(), dofs, "goal");
  require_finite(d.start, "start");
  require_finite(d.goal, "goal");
  const Eigen::Index n = d.centers.size();
  if (d.weights.rows() != dofs || d.weights.cols() != n) {
    throw Error("primitive: weights is " + std::to_string(d.weights.rows()) + " x " +
                std::to_string(d.weights.cols()) + ", expected " + std::to_string(dofs) + " x " +
                std::to_string(n) + " (dofs x basis count)");
  }
  require_finite(d.weights, "weights");
  if (d.scaling == ForcingScaling::kGoalOffset) {
    // Eq. (3) scales by (g - y0) and the start tangent by its ratio to the demonstration's:
    // a zero offset in the demonstration is ill-posed (the fitter refuses it too).
    for (Eigen::Index j = 0; j < dofs; ++j) {
      const double offset = d.goal[j] - d.start[j];
      if (!(std::abs(offset) >
            1e-12 * std::max({std::abs(d.goal[j]), std::abs(d.start[j]), 1e-300}))) {
        std::ostringstream message;
        message << "primitive: scaling goal-offset needs goal != start, but goal[" << j
                << "] = " << d.goal[j] << " and start[" << j << "] = " << d.start[j]
                << " (use scaling similarity or fixed)";
        throw Error(message.str());
      }
    }
  }
  if (d.kind == Kind::kAlDmp) {
    require_positive(d.length, "length");
    require_size(d.metric.size(), dofs, "metric");
    for (Eigen::Index j = 0; j < dofs; ++j) require_positive(d.metric[j], "metric");
    require_size(d.start_tangent.size(), dofs, "start_tangent");
    require_finite(d.start_tangent, "start_tangent");
    require_positive(d.speed_reference, "speed_reference");
    if (d.timing == Timing::kTimePhase) {
      // The timing basis has its own count (N_t), within the bounds of a basis.
      const Eigen::Index count = d.speed_weights.size();
      if (count < 2 || count > kMaxBasisCount) {
        std::ostringstream message;
        message << "primitive: speed_weights has " << count
                << " values; time-phase timing needs 2.." << kMaxBasisCount
                << " (the timing basis count)";
        throw Error(message.str());
      }
    } else {
      require_size(d.speed_weights.size(), n, "speed_weights");
    }
    require_finite(d.speed_weights, "speed_weights");
    require_positive(d.accel_reference, "accel_reference");
    if (d.timing == Timing::kTimePhase) {
      // The timing clock runs over T = L / v_ref (the duration when fitted); a clock that
      // disagrees with the duration by orders of magnitude is not a primitive of that duration.
      const double clock = d.length / d.speed_reference;
      if (!(clock >= 1e-3 * d.duration && clock <= 1e3 * d.duration)) {
        std::ostringstream message;
        message << "primitive: timing time-phase runs over length / speed_reference = " << clock
                << " s, not within a factor 1000 of the duration " << d.duration << " s";
        throw Error(message.str());
      }
    }
    require_size(d.accel_weights.size(), d.speed_weights.size(), "accel_weights");
    require_finite(d.accel_weights, "accel_weights");
  }
  return d;
}

}  // namespace

Primitive::Primitive(PrimitiveData data)
    : data_(validated(std::move(data))),
      basis_(data_.centers, data_.widths),
      timing_basis_(data_.kind == Kind::kAlDmp && data_.timing == Timing::kTimePhase
                        ? timing_basis_of(basis_, static_cast<int>(data_.speed_weights.size()),
                                          data_.gains.alpha_x)
                        : basis_) {}

Basis timing_basis_of(const Basis& path_basis, int count, double alpha_x) {
  if (count == path_basis.size())
    return Basis(path_basis.centers(), kTimingWidthScale * path_basis.widths());
  const Basis layout = Basis::paper_layout(count, alpha_x);
  return Basis(layout.centers(), kTimingWidthScale * layout.widths());
}

double Primitive::end_phase() const { return std::exp(-data_.gains.alpha_x); }

Eigen::VectorXd Primitive::forcing_weights_at(double x) const {
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(basis_.size());
  const BasisSpan span = basis_.evaluate(x, phi.data());
  Eigen::VectorXd result(dofs());
  for (int j = 0; j < dofs(); ++j) {
    Eigen::VectorXd row = data_.weights.row(j).transpose();
    result[j] = Basis::dot(span, phi.data(), row.data());
  }
  return result;
}

double Primitive::speed_at(double x) const {
  const Basis& basis = data_.timing == Timing::kTimePhase ? timing_basis_ : basis_;
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(basis.size());
  const BasisSpan span = basis.evaluate(x, phi.data());
  const double sum = Basis::dot(span, phi.data(), data_.speed_weights.data());
  return data_.speed_reference * (data_.timing == Timing::kTimePhase ? sum : 1.0 + sum);
}

double speed_clamp(double fitted, double knee, double* slope) noexcept {
  if (fitted >= knee) {
    if (slope != nullptr) *slope = 1.0;
    return fitted;
  }
  if (fitted <= 0.0) {
    if (slope != nullptr) *slope = 0.0;
    return 0.0;
  }
  // knee P(f / knee), P(t) = 6 t^3 - 8 t^4 + 3 t^5: P(0) = P'(0) = P''(0) = 0, P(1) = P'(1) = 1,
  // P''(1) = 0, P' > 0 between.
  const double t = fitted / knee;
  const double t2 = t * t;
  if (slope != nullptr) *slope = t2 * (18.0 - 32.0 * t + 15.0 * t2);
  return knee * t2 * t * (6.0 - 8.0 * t + 3.0 * t2);
}

double speed_floor_max(double a, double b, double* slope) noexcept {
  const double gap = a - b;
  const double root = std::sqrt(gap * gap + b * b);
  if (slope != nullptr) *slope = 0.5 * (1.0 + gap / root);
  return 0.5 * (a + b + root);
}

double terminal_envelope(double u, double* slope) noexcept {
  if (u >= 1.0) {
    if (slope != nullptr) *slope = 0.0;
    return 1.0;
  }
  if (u <= 0.0) {
    if (slope != nullptr) *slope = 0.0;
    return 0.0;
  }
  const double q = u * (2.0 - u);
  const double value = std::cbrt(q * q);
  if (slope != nullptr) *slope = (2.0 / 3.0) * value / q * (2.0 - 2.0 * u);
  return value;
}

double terminal_envelope_width(int basis_count) noexcept {
  return std::min(0.5, 2.0 / (basis_count - 1));
}

ExecutedSpeed executed_speed(double fitted, double fitted_slope_x, double x, double alpha_x,
                             double length, double envelope_width, double floor) noexcept {
  const double s = -length * std::log(x) / alpha_x;  // Eq. (12)
  const double width = envelope_width * length;
  double envelope_slope = 0.0;
  const double envelope = terminal_envelope((length - s) / width, &envelope_slope);
  double floor_slope = 0.0;
  const double speed = speed_floor_max(fitted * envelope, floor, &floor_slope);
  // du/dx = (-1/w) ds/dx = L / (w alpha_x x)
  const double du_dx = length / (width * alpha_x * x);
  const double slope = floor_slope * (fitted_slope_x * envelope + fitted * envelope_slope * du_dx);
  return {speed, slope};
}

double Primitive::executed_speed_at(double x) const {
  if (data_.timing == Timing::kTimePhase) {
    return speed_clamp(speed_at(x), kSpeedClampFraction * data_.speed_reference, nullptr);
  }
  return executed_speed(speed_at(x), 0.0, x, data_.gains.alpha_x, data_.length,
                        terminal_envelope_width(basis_count()),
                        kSpeedFloorFraction * data_.length / data_.duration)
      .speed;
}

double Primitive::acceleration_at(double x) const {
  const Basis& basis = data_.timing == Timing::kTimePhase ? timing_basis_ : basis_;
  Eigen::VectorXd phi = Eigen::VectorXd::Zero(basis.size());
  const BasisSpan span = basis.evaluate(x, phi.data());
  return data_.accel_reference * Basis::dot(span, phi.data(), data_.accel_weights.data());
}

}  // namespace aldmp
