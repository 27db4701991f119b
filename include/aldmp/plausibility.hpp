#pragma once
// The plausibility bounds of a primitive, one definition for both sides of the file: what
// `aldmp fit` refuses in a demonstration before it fits (read_csv(), check_bounds() in
// demonstration.hpp) and what loading refuses in a primitive file (primitive_io.cpp) and in its
// motion (check_plausible() in envelope.hpp, run by `aldmp inspect` and aldmpd). Reasons and
// measurements: src/envelope.cpp and docs/design.md, "Plausibility bounds".

namespace aldmp {

inline constexpr double kMinDuration = 1e-3;          // [s]
inline constexpr double kMaxDuration = 1e5;           // [s]
inline constexpr double kMaxPositionMagnitude = 1e6;  // [m or rad], of start, goal and setpoints
inline constexpr double kBoxFactor = 10.0;            // margin of the box, in reference lengths
inline constexpr double kVelocityFactor = 100.0;      // peak |v_j| <= factor L_j / T
inline constexpr double kAccelerationFactor = 1e4;    // peak |a_j| <= factor L_j / T^2
inline constexpr double kMinReferenceLength = 1e-4;   // floor of L_j [m or rad]
// Bound of basis.count in a primitive file (and of `aldmp fit --basis`): the fit grows with
// N^2 (N = 500 fits and assesses a 2000-sample demonstration in 1.6 s on the 2-core VM).
inline constexpr int kMaxBasisCount = 500;
// Bound of the degrees of freedom of a primitive (`dofs` in a file, the position columns of a
// demonstration): two 7-joint arms with hands and a torso, or a humanoid, are 30-60 joints; a
// recording of more columns is a table, not one motion (a 5-row CSV of 9,999 columns fitted
// for 7.6 s). The fit and its rollout cost grows linearly with it.
inline constexpr int kMaxDofs = 64;

}  // namespace aldmp
