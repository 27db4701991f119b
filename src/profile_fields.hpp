#pragma once
// Copies the AL-DMP fields that PrimitiveData and PosePrimitiveData share (same names, same
// meaning): the speed profile, the length and the start tangent.
namespace aldmp::detail {

template <typename From, typename To>
void copy_speed_profile(const From& from, To& to) {
  to.speed_reference = from.speed_reference;
  to.speed_weights = from.speed_weights;
  to.accel_reference = from.accel_reference;
  to.accel_weights = from.accel_weights;
}

template <typename From, typename To>
void copy_al_dmp_fields(const From& from, To& to) {
  to.length = from.length;
  to.start_tangent = from.start_tangent;
  copy_speed_profile(from, to);
}

}  // namespace aldmp::detail
