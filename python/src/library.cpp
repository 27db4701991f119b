// Statistical generalization (paper Section V-A): libraries of primitives at task parameters,
// and the Generalizer that makes a primitive for a new query.
#include <nanobind/eigen/dense.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "aldmp/generalize.hpp"
#include "bindings.hpp"

namespace aldmp::python {

void bind_library(nb::module_& m) {
  nb::class_<LibraryEntry>(m, "LibraryEntry",
                           "A primitive fitted at known task parameters (its query).")
      .def(
          "__init__",
          [](LibraryEntry* entry, const Primitive& primitive, nb::handle query,
             const std::string& source) {
            new (entry) LibraryEntry{primitive, to_vector(query, "query"), source};
          },
          "primitive"_a, "query"_a, "source"_a = "")
      .def_ro("primitive", &LibraryEntry::primitive)
      .def_prop_ro("query",
                   [](nb::pointer_and_handle<LibraryEntry> e) { return view(e.p->query, e.h); })
      .def_ro("source", &LibraryEntry::source);
  m.def("load_library", &load_library, "path"_a,
        "Reads a library file (aldmp-library/1): a list of LibraryEntry.");
  m.def(
      "save_library",
      [](const std::string& path, const std::vector<std::string>& primitive_paths,
         const std::vector<nb::handle>& queries) {
        std::vector<Eigen::VectorXd> vectors;
        for (const nb::handle& q : queries) vectors.push_back(to_vector(q, "query"));
        save_library(path, primitive_paths, vectors);
      },
      "path"_a, "primitive_paths"_a, "queries"_a,
      "Writes a library file listing the primitive files (as given) with their queries.");

  // One line per GeneralizerOptions field: these properties are the keywords of
  // aldmp.Generalizer().
  nb::class_<GeneralizerOptions>(
      m, "GeneralizerOptions",
      "Options of aldmp.Generalizer(); every property is one of its keywords.")
      .def(nb::init<>())
      .def_rw("width", &GeneralizerOptions::width,
              "kernel width (normalized units); None: by leave-one-out cross-validation")
      .def_rw("speed_from", &GeneralizerOptions::speed_from,
              "AL-DMP speed profile from this entry; None: generalized like the shape")
      .def_rw("span_margin", &GeneralizerOptions::span_margin,
              "fraction of the queries' extent that widens the span")
      .def_rw("allow_extrapolation", &GeneralizerOptions::allow_extrapolation,
              "accept queries outside the span");

  nb::class_<Generalizer>(m, "_Generalizer")
      .def(nb::init<std::vector<LibraryEntry>, GeneralizerOptions>(), "entries"_a, "options"_a)
      .def(
          "generalize",
          [](const Generalizer& g, nb::handle query, const std::string& name) {
            return g.generalize(to_vector(query, "query", g.query_dimension()), name);
          },
          "query"_a, "name"_a = "", "The primitive for `query` (locally weighted regression).")
      .def(
          "in_span",
          [](const Generalizer& g, nb::handle query) {
            return g.in_span(to_vector(query, "query", g.query_dimension()));
          },
          "query"_a)
      .def_prop_ro("width", &Generalizer::width)
      .def_prop_ro("query_dimension", &Generalizer::query_dimension)
      .def_prop_ro("entries", &Generalizer::entries, nb::rv_policy::copy);
}

}  // namespace aldmp::python
