// The aldmp extension module `aldmp._core`: errors, arrays, primitives, files and fitting.
// The keyword functions of the package (aldmp.fit(t, Y, kind=..., ...)) are thin Python over
// the option classes bound here (python/aldmp/__init__.py): each option class's properties
// are its table of keywords, so a new library option is one .def_* line below.
#include <nanobind/eigen/dense.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <new>
#include <sstream>

#include "aldmp/demonstration.hpp"
#include "aldmp/envelope.hpp"
#include "aldmp/error.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/primitive.hpp"
#include "aldmp/primitive_io.hpp"
#include "bindings.hpp"

namespace aldmp::python {

namespace {

std::string shape_text(const nb::ndarray<>& array) {
  std::string text = "(";
  for (size_t i = 0; i < array.ndim(); ++i) {
    text += (i ? ", " : "") + std::to_string(array.shape(i));
  }
  return text + (array.ndim() == 1 ? ",)" : ")");
}

// numpy.asarray(x, dtype=float64) as an ndarray (any layout); TypeError-like input (strings,
// ragged lists) becomes aldmp::Error naming `what`.
nb::ndarray<const double, nb::device::cpu> as_float_array(nb::handle value,
                                                          const std::string& what) {
  static nb::object asarray = nb::module_::import_("numpy").attr("asarray");
  nb::object converted;
  try {
    converted = asarray(value, "float64");
  } catch (nb::python_error& e) {
    throw Error(what + ": not an array of numbers (" + std::string(e.what()) + ")");
  }
  return nb::cast<nb::ndarray<const double, nb::device::cpu>>(converted);
}

}  // namespace

Eigen::VectorXd to_vector(nb::handle value, const std::string& what, long size) {
  const auto array = as_float_array(value, what);
  if (array.ndim() != 1) {
    throw Error(what + ": expected a 1-D array, got shape " + shape_text(nb::ndarray<>(array)));
  }
  const long count = static_cast<long>(array.shape(0));
  if (size >= 0 && count != size) {
    throw Error(what + ": expected " + std::to_string(size) + " values, got " +
                std::to_string(count));
  }
  Eigen::VectorXd vector(count);
  const int64_t stride = array.stride(0);
  for (long i = 0; i < count; ++i) vector[i] = array.data()[i * stride];
  return vector;
}

Eigen::MatrixXd to_matrix(nb::handle value, const std::string& what, long rows) {
  const auto array = as_float_array(value, what);
  if (array.ndim() != 2) {
    throw Error(what + ": expected a 2-D array (samples x dofs), got shape " +
                shape_text(nb::ndarray<>(array)));
  }
  const long count = static_cast<long>(array.shape(0));
  const long cols = static_cast<long>(array.shape(1));
  if (rows >= 0 && count != rows) {
    throw Error(what + ": " + std::to_string(count) + " rows, but there are " +
                std::to_string(rows) + " time stamps");
  }
  using Strides = Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>;
  const Eigen::Map<const Eigen::MatrixXd, 0, Strides> map(
      array.data(), count, cols, Strides(array.stride(1), array.stride(0)));
  return map;
}

Demonstration demonstration_from(nb::handle t, nb::handle y) {
  Demonstration demo;
  demo.source = "demonstration";
  demo.time = to_vector(t, "t");
  demo.positions = to_matrix(y, "Y", demo.time.size());
  return demo;
}

Eigen::VectorXd to_optional_vector(nb::handle value, const std::string& what, long size) {
  return value.is_none() ? Eigen::VectorXd() : to_vector(value, what, size);
}

namespace {

// An ndarray of a column-major Eigen object's data (1-D for a vector), read-only or not.
template <class Array, class Value>
Array array_of(const Value& value, nb::handle owner) {
  const size_t shape[2] = {static_cast<size_t>(value.rows()), static_cast<size_t>(value.cols())};
  const int64_t strides[2] = {1, static_cast<int64_t>(value.rows())};
  const size_t dimensions = Value::ColsAtCompileTime == 1 ? 1 : 2;
  return Array(const_cast<double*>(value.data()), dimensions, shape, owner, strides,
               nb::dtype<double>(), nb::device::cpu::value, 0, dimensions == 1 ? 'C' : 'F');
}

// A writable array that owns a copy of `value`.
template <class Value>
nb::object owned_array(const Value& value) {
  auto* owned = new Value(value);
  const nb::capsule owner(owned, [](void* p) noexcept { delete static_cast<Value*>(p); });
  return nb::cast(array_of<nb::ndarray<nb::numpy, double>>(*owned, owner));
}

}  // namespace

ReadOnlyArray view(const Eigen::VectorXd& vector, nb::handle owner) {
  return array_of<ReadOnlyArray>(vector, owner);
}

ReadOnlyArray view(const Eigen::MatrixXd& matrix, nb::handle owner) {
  return array_of<ReadOnlyArray>(matrix, owner);
}

nb::object copy(const Eigen::VectorXd& vector, bool none_if_empty) {
  if (none_if_empty && vector.size() == 0) return nb::none();
  return owned_array(vector);
}

nb::object copy(const Eigen::MatrixXd& matrix) { return owned_array(matrix); }

namespace {

Kind kind_from(const std::string& text) {
  const auto kind = parse_kind(text);
  if (!kind) throw Error("kind: '" + text + "' is not al-dmp or dmp");
  return *kind;
}

ForcingScaling scaling_from(const std::string& text) {
  const auto scaling = parse_scaling(text);
  if (!scaling) throw Error("scaling: '" + text + "' is not fixed, goal-offset or similarity");
  return *scaling;
}

Timing timing_from(const std::string& text) {
  const auto timing = parse_timing(text);
  if (!timing) throw Error("timing: '" + text + "' is not time-phase or arc-phase");
  return *timing;
}

// A read-only array property of Primitive (a view into the primitive's own data).
template <auto Member>
auto field_view() {
  return
      [](nb::pointer_and_handle<Primitive> self) { return view(self.p->data().*Member, self.h); };
}

std::string repr(const Primitive& p) {
  std::ostringstream text;
  text << "<aldmp.Primitive '" << p.name() << "': " << to_string(p.kind()) << ", " << p.dofs()
       << " dofs, N = " << p.basis_count() << ", T = " << p.duration() << " s";
  if (p.kind() == Kind::kAlDmp) text << ", L = " << p.length();
  return text.str() + ">";
}

}  // namespace

// NOLINTNEXTLINE(readability-function-size): a nanobind definition list, one line per binding
void bind_primitive(nb::module_& m) {
  // One line per FitOptions field: these properties are the keywords of aldmp.fit().
  nb::class_<FitOptions>(m, "FitOptions",
                         "Options of aldmp.fit(); every property is one of its keywords.")
      .def(nb::init<>())
      .def_prop_rw(
          "kind", [](const FitOptions& o) { return std::string(to_string(o.kind)); },
          [](FitOptions& o, const std::string& v) { o.kind = kind_from(v); },
          "'al-dmp' (arc-length DMP) or 'dmp' (standard DMP)")
      .def_rw("basis", &FitOptions::basis_count, "number N of basis functions (>= 2)")
      .def_prop_rw(
          "alpha_z", [](const FitOptions& o) { return o.gains.alpha_z; },
          [](FitOptions& o, double v) { o.gains.alpha_z = v; }, "gain alpha_z of Eqs. (1), (9)")
      .def_prop_rw(
          "beta_z", [](const FitOptions& o) { return o.gains.beta_z; },
          [](FitOptions& o, double v) { o.gains.beta_z = v; }, "gain beta_z of Eqs. (1), (9)")
      .def_prop_rw(
          "alpha_x", [](const FitOptions& o) { return o.gains.alpha_x; },
          [](FitOptions& o, double v) { o.gains.alpha_x = v; }, "phase gain alpha_x (Eqs. 4, 12)")
      .def_prop_rw(
          "scaling", [](const FitOptions& o) { return std::string(to_string(o.scaling)); },
          [](FitOptions& o, const std::string& v) { o.scaling = scaling_from(v); },
          "spatial scaling: 'fixed', 'goal-offset' (Eq. 3) or 'similarity' (turned and scaled)")
      .def_rw("min_arc_step", &FitOptions::min_arc_step,
              "delta of Eq. (18) in path units; None: 1e-3 L")
      .def_rw("smoothing", &FitOptions::smoothing,
              "sigma [s] of Gaussian smoothing before differentiation; 0: off")
      .def_prop_rw(
          "metric", [](const FitOptions& o) { return copy(o.metric, true); },
          [](FitOptions& o, nb::handle v) { o.metric = to_optional_vector(v, "metric"); },
          "per-DOF weights of the arc-length norm (Eq. 6); None: all ones")
      .def_prop_rw(
          "timing", [](const FitOptions& o) { return std::string(to_string(o.timing)); },
          [](FitOptions& o, const std::string& v) { o.timing = timing_from(v); },
          "AL-DMP speed profile: 'time-phase' (over time: the demonstration's timing, the default) "
          "or 'arc-phase' (the paper's Eq. 25)")
      .def_rw("timing_basis", &FitOptions::timing_basis_count,
              "time-phase: number N_t of basis functions of the speed profile; 0: automatic (N, or "
              "more for fast stops and dwells)")
      .def_rw("keep_start_delay", &FitOptions::keep_start_delay,
              "keep a noisy recording's leading rest (held still) as the start delay; False: the "
              "rests at both ends are trimmed")
      .def_rw("name", &FitOptions::name, "the primitive's name");

  nb::class_<Primitive>(m, "Primitive",
                        "A fitted movement primitive (immutable). Array properties are "
                        "read-only views of its data.")
      .def_prop_ro("name", &Primitive::name)
      .def_prop_ro(
          "kind", [](const Primitive& p) { return std::string(to_string(p.kind())); },
          "'al-dmp' or 'dmp'")
      .def_prop_ro("scaling",
                   [](const Primitive& p) { return std::string(to_string(p.data().scaling)); })
      .def_prop_ro(
          "timing", [](const Primitive& p) { return std::string(to_string(p.timing())); },
          "'time-phase' or 'arc-phase' (AL-DMP speed profile)")
      .def_prop_ro("alpha_z", [](const Primitive& p) { return p.gains().alpha_z; })
      .def_prop_ro("beta_z", [](const Primitive& p) { return p.gains().beta_z; })
      .def_prop_ro("alpha_x", [](const Primitive& p) { return p.gains().alpha_x; })
      .def_prop_ro("dofs", &Primitive::dofs)
      .def_prop_ro("basis_count", &Primitive::basis_count)
      .def_prop_ro(
          "timing_basis_count",
          [](const Primitive& p) { return static_cast<int>(p.data().speed_weights.size()); },
          "N_t, the number of speed weights (the timing basis count of time-phase timing; N for "
          "arc-phase, 0 for a DMP)")
      .def_prop_ro("duration", &Primitive::duration, "T [s] (tau of a standard DMP)")
      .def_prop_ro("length", &Primitive::length, "path length L (AL-DMP; 0 for a DMP)")
      .def_prop_ro("end_phase", &Primitive::end_phase, "exp(-alpha_x), the phase at s = L")
      .def_prop_ro("speed_reference", [](const Primitive& p) { return p.data().speed_reference; })
      .def_prop_ro("accel_reference", [](const Primitive& p) { return p.data().accel_reference; })
      .def_prop_ro("weights", field_view<&PrimitiveData::weights>(),
                   "shape weights, dofs x N (Eqs. 3, 24)")
      .def_prop_ro("centers", field_view<&PrimitiveData::centers>(), "basis centers c_i, N")
      .def_prop_ro("widths", field_view<&PrimitiveData::widths>(), "basis widths h_i, N")
      .def_prop_ro("start", field_view<&PrimitiveData::start>(), "y0, dofs")
      .def_prop_ro("goal", field_view<&PrimitiveData::goal>(), "g, dofs")
      .def_prop_ro("metric", field_view<&PrimitiveData::metric>(), "metric m (AL-DMP), dofs")
      .def_prop_ro("start_tangent", field_view<&PrimitiveData::start_tangent>(),
                   "y'(0) (AL-DMP), dofs")
      .def_prop_ro("speed_weights", field_view<&PrimitiveData::speed_weights>(),
                   "speed-profile weights v^s (Eq. 25), N")
      .def_prop_ro("accel_weights", field_view<&PrimitiveData::accel_weights>(),
                   "arc-length acceleration weights v^a (Eq. 27), N")
      .def("forcing_weights_at", &Primitive::forcing_weights_at, "x"_a,
           "sum_i w_i phi_i(x) per DOF (unscaled)")
      .def("speed_at", &Primitive::speed_at, "x"_a, "sdot(x) of Eq. (25), without the floor")
      .def("executed_speed_at", &Primitive::executed_speed_at, "x"_a,
           "sdot(x) through the floor and terminal envelope")
      .def("acceleration_at", &Primitive::acceleration_at, "x"_a, "sddot(x) of Eq. (27)")
      .def(
          "to_yaml", [](const Primitive& p) { return to_yaml(p); },
          "The YAML text of the file (aldmp-primitive/1).")
      .def(
          "save", [](const Primitive& p, const std::string& path) { save_primitive(p, path); },
          "path"_a, "Writes the primitive file atomically, byte for byte what `aldmp fit` writes.")
      .def(
          "check_plausible", [](const Primitive& p) { check_plausible(p, p.name()); },
          "Raises aldmp.Error unless the motion stays within the bounds aldmpd enforces at load.")
      .def("__eq__", [](const Primitive& a, const Primitive& b) { return a == b; })
      .def("__repr__", &repr)
      .def("__getstate__", [](const Primitive& p) { return to_yaml(p); })
      .def("__setstate__", [](Primitive& p, const std::string& text) {
        new (&p) Primitive(primitive_from_yaml(text, "<pickle>"));
      });

  m.def("load", &load_primitive, "path"_a, "Reads a primitive file (YAML, aldmp-primitive/1).");
  m.def("from_yaml", &primitive_from_yaml, "text"_a, "source"_a = "<string>",
        "Parses the YAML text of a primitive file.");
  m.def(
      "_fit",
      [](nb::handle t, nb::handle y, const FitOptions& options) {
        const Demonstration demo = demonstration_from(t, y);
        nb::gil_scoped_release unlocked;
        return fit(demo, options);
      },
      "t"_a, "Y"_a, "options"_a);

  nb::class_<Demonstration>(m, "Demonstration",
                            "A recorded demonstration: time stamps and positions.")
      .def_prop_ro(
          "time", [](nb::pointer_and_handle<Demonstration> d) { return view(d.p->time, d.h); },
          "K time stamps [s]")
      .def_prop_ro(
          "positions",
          [](nb::pointer_and_handle<Demonstration> d) { return view(d.p->positions, d.h); },
          "K x dofs")
      .def_ro("names", &Demonstration::names)
      .def_ro("source", &Demonstration::source);
  m.def(
      "read_csv",
      [](const std::string& path, int time_column, double time_scale,
         std::vector<std::string> columns) {
        CsvOptions options;
        options.time_column = time_column;
        options.time_scale = time_scale;
        options.columns = std::move(columns);
        return read_csv(path, options);
      },
      "path"_a, "time_column"_a = 0, "time_scale"_a = 1.0, "columns"_a = std::vector<std::string>(),
      "Reads a demonstration CSV as `aldmp fit` does (header row, '#' comments).");
  m.def(
      "smooth",
      [](nb::handle t, nb::handle y, double sigma) {
        Demonstration smoothed = smooth(demonstration_from(t, y), sigma);
        return copy(smoothed.positions);
      },
      "t"_a, "Y"_a, "sigma"_a,
      "Local-linear Gaussian smoothing of Y in time (sigma [s]); returns K x dofs.");
}

}  // namespace aldmp::python
