// Pose primitives (issue 15): fitting from time stamps, positions (K x 3) and quaternions
// (K x 4, w x y z), the primitive, its files, offline rollout and the reproduction assessment.
// The arrays of a PoseRollout are owned copies (its orientations are a vector of quaternions in
// C++, rows of w x y z here).
#include <nanobind/eigen/dense.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/variant.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <new>
#include <sstream>

#include "aldmp/error.hpp"
#include "aldmp/pose.hpp"
#include "aldmp/pose_io.hpp"
#include "aldmp/pose_rollout.hpp"
#include "aldmp/pose_stepper.hpp"
#include "aldmp/quaternion.hpp"
#include "bindings.hpp"

namespace aldmp::python {

namespace {

Kind pose_kind_from(const std::string& text) {
  const auto kind = parse_kind(text);
  if (!kind) throw Error("kind: '" + text + "' is not al-dmp or dmp");
  return *kind;
}

Eigen::Vector4d wxyz(const Eigen::Quaterniond& q) { return {q.w(), q.x(), q.y(), q.z()}; }

Eigen::MatrixXd quaternion_rows(const std::vector<Eigen::Quaterniond>& orientations) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(orientations.size()), 4);
  for (std::size_t k = 0; k < orientations.size(); ++k) {
    out.row(static_cast<Eigen::Index>(k)) = wxyz(orientations[k]).transpose();
  }
  return out;
}

// t (K), positions (K x 3), orientations (K x 4, w x y z): the recording rules of
// read_pose_csv (a quaternion off unit by more than kQuaternionNormTolerance is refused,
// others normalized; signs made continuous).
PoseDemonstration pose_demonstration_from(nb::handle t, nb::handle positions,
                                          nb::handle orientations) {
  PoseDemonstration demo;
  demo.source = "demonstration";
  demo.time = to_vector(t, "t");
  const Eigen::MatrixXd p = to_matrix(positions, "positions", demo.time.size());
  const Eigen::MatrixXd q = to_matrix(orientations, "orientations", demo.time.size());
  if (p.cols() != 3)
    throw Error("positions: expected K x 3 (x, y, z), got " + std::to_string(p.cols()) +
                " columns");
  if (q.cols() != 4) {
    throw Error("orientations: expected K x 4 (w, x, y, z), got " + std::to_string(q.cols()) +
                " columns");
  }
  std::vector<Eigen::Quaterniond> rotations;
  for (Eigen::Index k = 0; k < q.rows(); ++k) {
    Eigen::Quaterniond rotation(q(k, 0), q(k, 1), q(k, 2), q(k, 3));
    const double norm = rotation.norm();
    if (!std::isfinite(norm) || std::abs(norm - 1.0) > kQuaternionNormTolerance) {
      std::ostringstream message;
      message << "orientations[" << k << "]: |q| = " << norm << " (a unit quaternion within "
              << kQuaternionNormTolerance << " is needed)";
      throw Error(message.str());
    }
    rotations.push_back(rotation.normalized());
  }
  make_sign_continuous(rotations);
  for (Eigen::Index k = 0; k < p.rows(); ++k) {
    Pose pose;
    pose.position = p.row(k).transpose();
    pose.orientation = rotations[static_cast<std::size_t>(k)];
    demo.poses.push_back(pose);
  }
  validate(demo);
  return demo;
}

Pose pose_from(nb::handle position, nb::handle orientation) {
  Pose pose;
  pose.position = to_vector(position, "position", 3);
  const Eigen::VectorXd q = to_vector(orientation, "orientation", 4);
  pose.orientation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  return pose;
}

std::string repr(const PosePrimitive& p) {
  std::ostringstream text;
  text << "<aldmp.PosePrimitive '" << p.name() << "': " << to_string(p.kind())
       << ", N = " << p.basis_count() << ", T = " << p.duration() << " s";
  if (p.kind() == Kind::kAlDmp)
    text << ", L = " << p.length() << ", angular_scale = " << p.angular_scale();
  return text.str() + ">";
}

// The rollout's arrays, owned (rows: samples).
struct PoseTrajectory {
  Eigen::VectorXd t, phase, s, sdot;
  Eigen::MatrixXd position, orientation, linear_velocity, angular_velocity, linear_acceleration,
      angular_acceleration;
  double path_end_time = 0.0;
  bool finished = false;
};

PoseTrajectory trajectory_of(const PoseRollout& r) {
  return {r.time,
          r.phase,
          r.arc_length,
          r.arc_speed,
          r.position,
          quaternion_rows(r.orientation),
          r.linear_velocity,
          r.angular_velocity,
          r.linear_acceleration,
          r.angular_acceleration,
          r.path_end_time,
          r.finished};
}

PoseRolloutOptions rollout_options(double period, double speed_scale,
                                   std::optional<double> max_time, nb::handle goal_position,
                                   nb::handle goal_orientation) {
  PoseRolloutOptions options;
  options.stepper.stepper.period = period;
  options.speed_scale = speed_scale;
  options.max_time = max_time;
  if (!goal_position.is_none() || !goal_orientation.is_none()) {
    if (goal_position.is_none() || goal_orientation.is_none()) {
      throw Error("goal: give goal_position and goal_orientation together");
    }
    options.goal = pose_from(goal_position, goal_orientation);
  }
  return options;
}

template <auto Member>
auto trajectory_view() {
  return [](nb::pointer_and_handle<PoseTrajectory> self) { return view(self.p->*Member, self.h); };
}

}  // namespace

// NOLINTNEXTLINE(readability-function-size): a nanobind definition list, one line per binding
void bind_pose(nb::module_& m) {
  nb::class_<PoseFitOptions>(m, "PoseFitOptions",
                             "Options of aldmp.fit_pose(); every property is one of its keywords.")
      .def(nb::init<>())
      .def_prop_rw(
          "kind", [](const PoseFitOptions& o) { return std::string(to_string(o.kind)); },
          [](PoseFitOptions& o, const std::string& v) { o.kind = pose_kind_from(v); },
          "'al-dmp' (arc-length DMP) or 'dmp' (standard DMP)")
      .def_rw("basis", &PoseFitOptions::basis_count, "number N of basis functions (>= 2)")
      .def_prop_rw(
          "alpha_z", [](const PoseFitOptions& o) { return o.gains.alpha_z; },
          [](PoseFitOptions& o, double v) { o.gains.alpha_z = v; }, "gain alpha_z")
      .def_prop_rw(
          "beta_z", [](const PoseFitOptions& o) { return o.gains.beta_z; },
          [](PoseFitOptions& o, double v) { o.gains.beta_z = v; }, "gain beta_z")
      .def_prop_rw(
          "alpha_x", [](const PoseFitOptions& o) { return o.gains.alpha_x; },
          [](PoseFitOptions& o, double v) { o.gains.alpha_x = v; }, "phase gain alpha_x")
      .def_rw("min_arc_step", &PoseFitOptions::min_arc_step,
              "delta of Eq. (18) in the pose metric; None: automatic")
      .def_rw("smoothing", &PoseFitOptions::smoothing, "sigma [s]; None: automatic, 0: off")
      .def_rw("angular_scale", &PoseFitOptions::angular_scale,
              "rho [m/rad] of the pose metric ds^2 = |dp|^2 + rho^2 dtheta^2")
      .def_rw("name", &PoseFitOptions::name, "the primitive's name");

  nb::class_<PosePrimitive>(
      m, "PosePrimitive",
      "A fitted pose primitive (immutable): position and unit-quaternion orientation.")
      .def_prop_ro("name", &PosePrimitive::name)
      .def_prop_ro("kind", [](const PosePrimitive& p) { return std::string(to_string(p.kind())); })
      .def_prop_ro("basis_count", &PosePrimitive::basis_count)
      .def_prop_ro("duration", &PosePrimitive::duration, "T [s]")
      .def_prop_ro("length", &PosePrimitive::length, "L in the pose metric (AL-DMP; 0 for a DMP)")
      .def_prop_ro("angular_scale", &PosePrimitive::angular_scale, "rho [m/rad] (AL-DMP)")
      .def_prop_ro(
          "weights",
          [](nb::pointer_and_handle<PosePrimitive> s) { return view(s.p->data().weights, s.h); },
          "6 x N: rows 0-2 position, 3-5 the orientation's chart")
      .def_prop_ro(
          "start_position",
          [](const PosePrimitive& p) { return copy(Eigen::VectorXd(p.data().start.position)); })
      .def_prop_ro(
          "start_orientation",
          [](const PosePrimitive& p) {
            return copy(Eigen::VectorXd(wxyz(p.data().start.orientation)));
          },
          "w, x, y, z")
      .def_prop_ro(
          "goal_position",
          [](const PosePrimitive& p) { return copy(Eigen::VectorXd(p.data().goal.position)); })
      .def_prop_ro(
          "goal_orientation",
          [](const PosePrimitive& p) {
            return copy(Eigen::VectorXd(wxyz(p.data().goal.orientation)));
          },
          "w, x, y, z")
      .def(
          "to_yaml", [](const PosePrimitive& p) { return to_yaml(p); },
          "The YAML text of the file (space: pose).")
      .def(
          "save",
          [](const PosePrimitive& p, const std::string& path) { save_pose_primitive(p, path); },
          "path"_a, "Writes the pose primitive file atomically (save_pose_primitive).")
      .def("__eq__", [](const PosePrimitive& a, const PosePrimitive& b) { return a == b; })
      .def("__repr__", &repr)
      .def("__getstate__", [](const PosePrimitive& p) { return to_yaml(p); })
      .def("__setstate__", [](PosePrimitive& p, const std::string& text) {
        new (&p) PosePrimitive(pose_primitive_from_yaml(text, "<pickle>"));
      });

  m.def(
      "_fit_pose",
      [](nb::handle t, nb::handle positions, nb::handle orientations,
         const PoseFitOptions& options) {
        const PoseDemonstration demo = pose_demonstration_from(t, positions, orientations);
        nb::gil_scoped_release unlocked;
        return fit_pose(demo, options);
      },
      "t"_a, "positions"_a, "orientations"_a, "options"_a);
  m.def(
      "read_pose_csv",
      [](const std::string& path, std::vector<std::string> columns) {
        const PoseDemonstration demo = read_pose_csv(path, columns);
        Eigen::MatrixXd positions(demo.samples(), 3);
        std::vector<Eigen::Quaterniond> orientations;
        for (int k = 0; k < demo.samples(); ++k) {
          positions.row(k) = demo.poses[static_cast<std::size_t>(k)].position.transpose();
          orientations.push_back(demo.poses[static_cast<std::size_t>(k)].orientation);
        }
        return nb::make_tuple(copy(demo.time), copy(positions),
                              copy(quaternion_rows(orientations)));
      },
      "path"_a, "columns"_a = std::vector<std::string>(),
      "Reads a pose CSV (t,x,y,z,qw,qx,qy,qz or the named columns): (t, positions K x 3, "
      "orientations K x 4) "
      "with signs made continuous and quaternions normalized.");
  m.def("load_pose", &load_pose_primitive, "path"_a, "Reads a pose primitive file.");
  m.def("load_any", &load_any_primitive, "path"_a,
        "Reads a primitive file of either kind: an aldmp.Primitive or an aldmp.PosePrimitive.");

  nb::class_<PoseTrajectory>(
      m, "PoseTrajectory",
      "An offline pose rollout: arrays with a row per sample (orientation: w, x, y, z).")
      .def_prop_ro("t", trajectory_view<&PoseTrajectory::t>())
      .def_prop_ro("phase", trajectory_view<&PoseTrajectory::phase>())
      .def_prop_ro("s", trajectory_view<&PoseTrajectory::s>(), "arc length in the pose metric")
      .def_prop_ro("sdot", trajectory_view<&PoseTrajectory::sdot>())
      .def_prop_ro("position", trajectory_view<&PoseTrajectory::position>(), "samples x 3 [m]")
      .def_prop_ro("orientation", trajectory_view<&PoseTrajectory::orientation>(),
                   "samples x 4, unit quaternions")
      .def_prop_ro("linear_velocity", trajectory_view<&PoseTrajectory::linear_velocity>())
      .def_prop_ro("angular_velocity", trajectory_view<&PoseTrajectory::angular_velocity>(),
                   "world frame [rad/s]")
      .def_prop_ro("linear_acceleration", trajectory_view<&PoseTrajectory::linear_acceleration>())
      .def_prop_ro("angular_acceleration", trajectory_view<&PoseTrajectory::angular_acceleration>())
      .def_ro("path_end_time", &PoseTrajectory::path_end_time)
      .def_ro("finished", &PoseTrajectory::finished);
  m.def(
      "_rollout_pose",
      [](const PosePrimitive& p, double period, double speed_scale, std::optional<double> max_time,
         nb::handle goal_position, nb::handle goal_orientation) {
        const PoseRolloutOptions options =
            rollout_options(period, speed_scale, max_time, goal_position, goal_orientation);
        nb::gil_scoped_release unlocked;
        return trajectory_of(rollout_pose(p, options));
      },
      "primitive"_a, "period"_a, "speed_scale"_a, "max_time"_a.none(), "goal_position"_a.none(),
      "goal_orientation"_a.none());
  nb::class_<PoseSetpoint>(m, "PoseSetpoint",
                           "One period of a PoseStepper (make one, pass it to step()).")
      .def(nb::init<>())
      .def_ro("time", &PoseSetpoint::time)
      .def_prop_ro("state", [](const PoseSetpoint& s) { return std::string(to_string(s.state)); })
      .def_ro("phase", &PoseSetpoint::phase)
      .def_ro("arc_length", &PoseSetpoint::arc_length)
      .def_ro("arc_speed", &PoseSetpoint::arc_speed)
      .def_ro("speed_scale", &PoseSetpoint::speed_scale)
      .def_prop_ro("position",
                   [](const PoseSetpoint& s) { return copy(Eigen::VectorXd(s.position)); })
      .def_prop_ro(
          "orientation",
          [](const PoseSetpoint& s) { return copy(Eigen::VectorXd(wxyz(s.orientation))); },
          "w, x, y, z")
      .def_prop_ro("linear_velocity",
                   [](const PoseSetpoint& s) { return copy(Eigen::VectorXd(s.linear_velocity)); })
      .def_prop_ro("angular_velocity",
                   [](const PoseSetpoint& s) { return copy(Eigen::VectorXd(s.angular_velocity)); })
      .def_prop_ro(
          "linear_acceleration",
          [](const PoseSetpoint& s) { return copy(Eigen::VectorXd(s.linear_acceleration)); })
      .def_prop_ro("angular_acceleration", [](const PoseSetpoint& s) {
        return copy(Eigen::VectorXd(s.angular_acceleration));
      });
  const auto accepted = [](CommandResult result, const char* command) {
    if (result != CommandResult::kAccepted)
      throw Error(std::string(command) + ": " + to_string(result));
  };
  nb::class_<PoseStepper>(
      m, "PoseStepper",
      "The real-time PoseStepper of aldmpd: one control period per step(out). Commands not "
      "accepted raise aldmp.Error.")
      .def(
          "__init__",
          [](PoseStepper* self, const PosePrimitive& p, double period) {
            PoseStepperOptions options;
            options.stepper.period = period;
            new (self) PoseStepper(p, options);
          },
          "primitive"_a, "period"_a = 1e-3)
      .def(
          "start", [accepted](PoseStepper& s) { accepted(s.start(), "start"); },
          "From the held pose towards the primitive's goal.")
      .def(
          "set_goal",
          [accepted](PoseStepper& s, nb::handle position, nb::handle orientation) {
            accepted(s.set_goal(pose_from(position, orientation)), "set_goal");
          },
          "position"_a, "orientation"_a)
      .def("set_speed_scale",
           [accepted](PoseStepper& s, double k) {
             accepted(s.set_speed_scale(k), "set_speed_scale");
           })
      .def("pause", [accepted](PoseStepper& s) { accepted(s.pause(), "pause"); })
      .def("resume", [accepted](PoseStepper& s) { accepted(s.resume(), "resume"); })
      .def("stop", [accepted](PoseStepper& s) { accepted(s.stop(), "stop"); })
      .def("seek_phase",
           [accepted](PoseStepper& s, double x) { accepted(s.seek_phase(x), "seek_phase"); })
      .def(
          "step",
          [](PoseStepper& s, PoseSetpoint& out) {
            if (s.step(out) != StepResult::kOk) throw Error("step: the integrator failed");
            return std::string(to_string(out.state));
          },
          "out"_a,
          "Advances one period into `out`; returns its state ('running', 'finished', ...).")
      .def_prop_ro("state", [](const PoseStepper& s) { return std::string(to_string(s.state())); });

  m.def(
      "_assess_pose",
      [](const PosePrimitive& p, nb::handle t, nb::handle positions, nb::handle orientations,
         double period) {
        const PoseDemonstration demo = pose_demonstration_from(t, positions, orientations);
        PoseRolloutOptions options;
        options.stepper.stepper.period = period;
        const PoseReproduction r = assess_pose(p, demo, options);
        nb::dict out;
        out["position_temporal_rms"] = r.position_temporal_rms;
        out["position_temporal_max"] = r.position_temporal_max;
        out["angle_temporal_rms"] = r.angle_temporal_rms;
        out["angle_temporal_max"] = r.angle_temporal_max;
        out["position_spatial_rms"] = r.position_spatial_rms;
        out["position_spatial_max"] = r.position_spatial_max;
        out["angle_spatial_rms"] = r.angle_spatial_rms;
        out["angle_spatial_max"] = r.angle_spatial_max;
        out["position_goal_error"] = r.position_goal_error;
        out["angle_goal_error"] = r.angle_goal_error;
        out["position_path_length"] = r.position_path_length;
        out["rotation_angle"] = r.rotation_angle;
        out["length"] = r.length;
        return out;
      },
      "primitive"_a, "t"_a, "positions"_a, "orientations"_a, "period"_a);
}

}  // namespace aldmp::python
