// ctrlgen runtime for the Python bindings (`ctrlgen generate --python`): what
// a generated NAME/python_module.cpp needs to hand NumPy arrays and Python
// numbers to a generated law and back. Not for firmware: it includes
// pybind11 and throws (Python exceptions), which generated laws never do.
//
// Every value that enters a law is checked on the way in, so that a wrong
// call is a Python exception naming what was wrong instead of a law computed
// on garbage: an array of another shape (ValueError "x: expected shape (3,),
// got (2,)"), an entry or a number that is not finite (ValueError "x[2] = nan
// is not finite"). The arrays are read in place (c_style, converted only
// where their dtype or layout is another: a float64 array handed to the
// float32 module is converted, as NumPy would); what a law returns is copied
// into a new array of its own, as small as the law's vectors.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <string>

#include "ctrlgen/runtime.hpp"

namespace ctrlgen::python {

namespace py = pybind11;

// The shape of a runtime vector or matrix: its scalar, rows, and columns (0 for a vector).
template <class T>
struct Shape;
template <typename Scalar, int N>
struct Shape<Vector<Scalar, N>> {
    using scalar = Scalar;
    static constexpr int rows = N, cols = 0, size = N;
};
template <typename Scalar, int R, int C>
struct Shape<Matrix<Scalar, R, C>> {
    using scalar = Scalar;
    static constexpr int rows = R, cols = C, size = R * C;
};

// What a vector or matrix argument is given as: an array of its scalar, in C order.
template <class V>
using ArrayOf = py::array_t<typename Shape<V>::scalar, py::array::c_style | py::array::forcecast>;

template <class V>
std::string shape_text() {
    using S = Shape<V>;
    return S::cols == 0 ? "(" + std::to_string(S::rows) + ",)" : "(" + std::to_string(S::rows) + ", " + std::to_string(S::cols) + ")";
}

inline std::string number_text(double v) {
    if (std::isnan(v)) return "nan";
    return v > 0 ? "inf" : "-inf";
}

// A Python number as the law's scalar; ValueError naming `name` if it is not finite.
template <typename Scalar>
Scalar finite(Scalar v, const std::string& name) {
    if (!std::isfinite(v)) throw py::value_error(name + " = " + number_text(static_cast<double>(v)) + " is not finite");
    return v;
}

// The array as the law's V; ValueError naming `name` where its shape is another or an entry is not finite.
template <class V>
V from_array(const ArrayOf<V>& a, const std::string& name) {
    using S = Shape<V>;
    const bool matrix = S::cols > 0;
    const bool shaped = a.ndim() == (matrix ? 2 : 1) && a.shape(0) == S::rows && (!matrix || a.shape(1) == S::cols);
    if (!shaped) {
        std::string got = "(";
        for (py::ssize_t i = 0; i < a.ndim(); ++i) got += (i ? ", " : "") + std::to_string(a.shape(i));
        got += a.ndim() == 1 ? ",)" : ")";
        throw py::value_error(name + ": expected shape " + shape_text<V>() + ", got " + got);
    }
    V v{};
    const auto* data = a.data();
    for (int i = 0; i < S::size; ++i) {
        if (!std::isfinite(data[i])) {
            const std::string at = matrix ? std::to_string(i / (S::cols > 0 ? S::cols : 1)) + ", " +
                                                std::to_string(i % (S::cols > 0 ? S::cols : 1))
                                          : std::to_string(i);
            throw py::value_error(name + "[" + at + "] = " + number_text(static_cast<double>(data[i])) + " is not finite");
        }
        v.data[i] = data[i];
    }
    return v;
}

// A new array holding v (shape (N,) or (R, C)).
template <class V>
py::array_t<typename Shape<V>::scalar> to_array(const V& v) {
    using S = Shape<V>;
    py::array_t<typename S::scalar> a =
        S::cols == 0 ? py::array_t<typename S::scalar>(py::ssize_t(S::rows))
                     : py::array_t<typename S::scalar>(std::vector<py::ssize_t>{S::rows, S::cols});
    auto* data = a.mutable_data();
    for (int i = 0; i < S::size; ++i) data[i] = v.data[i];
    return a;
}

// A record's field `name` of a vector or matrix type as a NumPy property: read as a new
// array, written from an array of its shape with finite entries.
template <class Record, class V>
void vector_property(py::class_<Record>& c, const char* name, const char* record, V Record::*field, const char* doc) {
    const std::string where = std::string(record) + "." + name;
    c.def_property(
        name, [field](const Record& r) { return to_array(r.*field); },
        [field, where](Record& r, const ArrayOf<V>& a) { r.*field = from_array<V>(a, where); }, doc);
}

// A scalar field as a property that refuses a value that is not finite.
template <class Record, typename Scalar>
void scalar_property(py::class_<Record>& c, const char* name, const char* record, Scalar Record::*field, const char* doc) {
    const std::string where = std::string(record) + "." + name;
    c.def_property(
        name, [field](const Record& r) { return r.*field; },
        [field, where](Record& r, Scalar v) { r.*field = finite(v, where); }, doc);
}

// repr(record): its name and every field as `name=value`.
template <class Record>
void readable(py::class_<Record>& c, const char* name) {
    const std::string record = name;
    c.def("__repr__", [record](py::object self) {
        std::string s = record + "(";
        bool first = true;
        for (py::handle field : self.attr("_fields")) {
            s += (first ? "" : ", ") + py::str(field).cast<std::string>() + "=" + py::repr(self.attr(field)).cast<std::string>();
            first = false;
        }
        return s + ")";
    });
}

}  // namespace ctrlgen::python
