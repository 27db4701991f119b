#pragma once
// Shared pieces of the aldmp extension module (_core): NumPy in and out, and the
// declarations of the binding units. Arrays come in as anything numpy.asarray takes (copied
// once into the library's Eigen types, which own their data) and go out as read-only views of
// the C++ object that holds them (no copy; the view keeps that object alive).
#include <string>

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <Eigen/Core>

#include "aldmp/demonstration.hpp"

namespace aldmp::python {

namespace nb = nanobind;
using namespace nb::literals;

using ReadOnlyArray = nb::ndarray<nb::numpy, const double>;

// A 1-D float64 array as a vector; `size` >= 0 demands that many entries. Throws aldmp::Error
// "<what>: ..." naming the shape it got.
Eigen::VectorXd to_vector(nb::handle array, const std::string& what, long size = -1);
// A 2-D float64 array (rows x cols) as a matrix; `rows` >= 0 demands that many rows.
Eigen::MatrixXd to_matrix(nb::handle array, const std::string& what, long rows = -1);
// An optional vector: None -> empty.
Eigen::VectorXd to_optional_vector(nb::handle array, const std::string& what, long size = -1);

// A demonstration from time stamps t (K) and positions Y (K x dofs), source "demonstration".
Demonstration demonstration_from(nb::handle t, nb::handle y);

// Read-only views of data owned by the Python object `owner`.
ReadOnlyArray view(const Eigen::VectorXd& vector, nb::handle owner);
ReadOnlyArray view(const Eigen::MatrixXd& matrix, nb::handle owner);  // column-major strides
// An owned copy (for values computed on the fly), or None when empty and `none_if_empty`.
nb::object copy(const Eigen::VectorXd& vector, bool none_if_empty = false);
nb::object copy(const Eigen::MatrixXd& matrix);

void bind_primitive(nb::module_& m);
void bind_execution(nb::module_& m);
void bind_library(nb::module_& m);
void bind_pose(nb::module_& m);
void bind_wire(nb::module_& m);

}  // namespace aldmp::python
