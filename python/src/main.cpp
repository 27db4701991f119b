// NB_MODULE of aldmp._core; the pieces are bound in module.cpp, execution.cpp, library.cpp,
// pose.cpp and wire.cpp.
#include "aldmp/error.hpp"
#include "bindings.hpp"

NB_MODULE(_core, m) {
  namespace nb = nanobind;
  m.doc() = "The C++ core of the aldmp package (use the package: import aldmp).";
  m.attr("__version__") = ALDMP_VERSION;
  // aldmp::Error (bad input, files) becomes aldmp.Error, a ValueError, with the library's message.
  // NOLINTNEXTLINE(bugprone-unused-raii,bugprone-throw-keyword-missing): registers the type
  nb::exception<aldmp::Error>(m, "Error", PyExc_ValueError);
  aldmp::python::bind_primitive(m);
  aldmp::python::bind_execution(m);
  aldmp::python::bind_library(m);
  aldmp::python::bind_pose(m);
  aldmp::python::bind_wire(m);
}
