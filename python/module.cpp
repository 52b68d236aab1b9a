// The extension module facet._facet; the package facet (python/facet/__init__.py) re-exports it.
// facet::Error reaches Python as facet.Error (a RuntimeError) with the code's name and the location.
#include <pybind11/pybind11.h>

#include "bindings.hpp"
#include "facet/core/error.hpp"
#include "facet/version.hpp"

namespace facet::python {
namespace {

namespace py = pybind11;

void bindError(py::module_& m) {
  // Kept for the interpreter's life (never destroyed: the translator may run until it ends).
  static auto* type = new py::object(py::reinterpret_steal<py::object>(
      PyErr_NewExceptionWithDoc("facet._facet.Error",
                                "facet's error: .code (e.g. 'invalid-argument', 'refused'), .face, .hole and "
                                ".element where the input's part is known",
                                PyExc_RuntimeError, nullptr)));
  m.attr("Error") = *type;
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      py::object error = (*type)(e.what());
      error.attr("code") = py::str(std::string(errorCodeName(e.code())));
      error.attr("face") = e.where().face ? py::cast(*e.where().face) : py::none();
      error.attr("hole") = e.where().hole ? py::cast(*e.where().hole) : py::none();
      error.attr("element") = e.where().element ? py::cast(*e.where().element) : py::none();
      PyErr_SetObject(type->ptr(), error.ptr());
    }
  });
}

}  // namespace
}  // namespace facet::python

PYBIND11_MODULE(_facet, m) {
  m.doc() = "facet: a B-Rep world model kept valid from view to view (the C++ library's Python module)";
  m.attr("__version__") = FACET_VERSION_STRING;
  facet::python::bindError(m);
  facet::python::bindBrep(m);
  facet::python::bindTracker(m);
  facet::python::bindTools(m);
}
