#include "stepper/model.hpp"

#include <cmath>

namespace aldmp::detail {

double round_up(double duration, double period) noexcept {
  if (duration <= 0.0) return 0.0;
  return std::ceil(duration / period - 1e-9) * period;
}

Model::Model(const Primitive& p, int spatial_dofs)
    : primitive(p),
      dofs(p.dofs()),
      basis_count(p.basis_count()),
      arc_length_model(p.kind() == Kind::kAlDmp),
      time_phase(arc_length_model && p.data().timing == Timing::kTimePhase),
      offset_scaling(p.data().scaling == ForcingScaling::kGoalOffset),
      spatial(p, spatial_dofs) {
  similarity = p.data().scaling == ForcingScaling::kSimilarity && !spatial.closed_loop();
  const PrimitiveData& d = p.data();
  length = d.length;
  duration = d.duration;
  alpha_z = d.gains.alpha_z;
  beta_z = d.gains.beta_z;
  alpha_x = d.gains.alpha_x;
  end_phase = p.end_phase();
  speed_reference = d.speed_reference;
  accel_reference = d.accel_reference;
  envelope_width = terminal_envelope_width(basis_count);
  speed_floor = kSpeedFloorFraction * (arc_length_model ? length / duration : 0.0);
  speed_knee = kSpeedClampFraction * speed_reference;
  settle_tau = arc_length_model ? length / speed_reference : duration;
  weights.resize(static_cast<std::size_t>(dofs) * basis_count);
  for (int j = 0; j < dofs; ++j) {
    for (int i = 0; i < basis_count; ++i) weights[j * basis_count + i] = d.weights(j, i);
  }
  speed_weights = d.speed_weights.data();
  accel_weights = d.accel_weights.data();
  metric.assign(dofs, 1.0);
  if (arc_length_model) metric.assign(d.metric.data(), d.metric.data() + dofs);
}

}  // namespace aldmp::detail
