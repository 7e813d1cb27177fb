// Python bindings (module `rtmsk_client`) over the C++ reader. Frames come
// back as read-only numpy arrays that view the pipeline's shared memory
// itself, without copies; Frame.intact() says whether the pipeline has since
// reused that slot (one ring later), and Frame.copy() detaches a snapshot.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstring>
#include <memory>

#include "rtmsk/reader.hpp"

namespace py = pybind11;
using rtmsk::client::Field;
using rtmsk::client::Frame;
using rtmsk::client::Reader;

namespace {

// A frame in shared memory, kept alive (with its mapping) by its reader.
struct PyFrame {
    std::shared_ptr<Reader> reader;  // owns the mapping the arrays view
    std::shared_ptr<Frame> owned;    // set for copies
    const Frame* frame = nullptr;
    std::uint64_t position = 0;

    bool intact() const { return owned || reader->isIntact(position); }
    py::array view(py::object self, const double* data, std::size_t n, std::size_t columns = 0) const {
        const std::vector<py::ssize_t> shape = columns ? std::vector<py::ssize_t>{static_cast<py::ssize_t>(n), static_cast<py::ssize_t>(columns)}
                                                       : std::vector<py::ssize_t>{static_cast<py::ssize_t>(n)};
        const std::vector<py::ssize_t> strides = columns ? std::vector<py::ssize_t>{static_cast<py::ssize_t>(columns * sizeof(double)), sizeof(double)}
                                                         : std::vector<py::ssize_t>{sizeof(double)};
        py::array a(py::dtype::of<double>(), shape, strides, data, self);  // `self` keeps the mapping alive
        py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
        return a;
    }
};

// A read-only numpy property over one of the frame's arrays, as the running
// pipeline's layout places and sizes it; `width` columns (0 = one-dimensional).
auto arrayProperty(Field field, std::size_t width = 0) {
    return [field, width](py::object self) {
        const auto& f = self.cast<const PyFrame&>();
        const auto& layout = f.reader->getLayout();
        const std::size_t n = layout.getLength(field);
        return f.view(self, layout.get(*f.frame, field), width ? n / width : n, width);
    };
}

// A snapshot of a whole frame (header and arrays), detached from shared memory.
PyFrame copyOf(const std::shared_ptr<Reader>& reader, const Frame& frame) {
    const std::size_t bytes = reader->getLayout().frameBytes;
    std::shared_ptr<Frame> owned(rtmsk::pipeline::allocateSized<Frame>(bytes).release(), std::default_delete<Frame[]>());
    std::memcpy(static_cast<void*>(owned.get()), &frame, bytes);
    PyFrame c{reader, owned, owned.get(), 0};
    return c;
}

}  // namespace

PYBIND11_MODULE(rtmsk_client, m) {
    m.doc() = "Read a running rtmsk pipeline from Python (read-only, zero-copy).";
    py::register_exception<rtmsk::client::NotRunning>(m, "NotRunning");

    py::class_<PyFrame>(m, "Frame")
        .def_property_readonly("sequence", [](const PyFrame& f) { return f.frame->sequence; })
        .def_property_readonly("time", [](const PyFrame& f) { return f.frame->time; })
        .def_property_readonly("end_of_stream", [](const PyFrame& f) { return (f.frame->flags & rtmsk::pipeline::kEndOfStream) != 0; })
        .def_property_readonly("converged", [](const PyFrame& f) { return f.frame->converged != 0; })
        .def_property_readonly("valid", [](const PyFrame& f) { return (f.frame->flags & rtmsk::pipeline::kInvalidPose) == 0; },
                               "False when too few markers determined the model: no pose (q, tau... are NaN)")
        .def_property_readonly("markers_used", [](const PyFrame& f) { return f.frame->markersUsed; })
        .def_property_readonly("markers_rejected", [](const PyFrame& f) { return f.frame->markersRejected; })
        .def_property_readonly("marker_error_rms", [](const PyFrame& f) { return f.frame->rmsError; })
        .def_property_readonly("marker_error_max", [](const PyFrame& f) { return f.frame->maxError; })
        .def_property_readonly("markers_filled", [](const PyFrame& f) { return f.frame->markersFilled; }, "markers gap filling placed this frame")
        .def_property_readonly("marker_fill", arrayProperty(Field::MarkerFill), "per marker task: 0 seen, 1 filled ([gaps]), 2 missing")
        .def_property_readonly("stamps_ns",
                               [](const PyFrame& f) {
                                   py::dict d;
                                   const auto& names = f.reader->getLabels().stamps;
                                   for (std::size_t i = 0; i < names.size(); ++i) d[py::str(names[i])] = f.frame->stamps[i];
                                   return d;
                               })
        .def_property_readonly("q_ik", arrayProperty(Field::QIk))
        .def_property_readonly("q", arrayProperty(Field::Q))
        .def_property_readonly("qd", arrayProperty(Field::Qd))
        .def_property_readonly("qdd", arrayProperty(Field::Qdd))
        .def_property_readonly("tau", arrayProperty(Field::Tau))
        .def_property_readonly("markers", arrayProperty(Field::Markers, 3), "the measured markers (r.markers), ground, m; NaN: missing")
        .def_property_readonly("plates", arrayProperty(Field::Plates, 9), "as measured: force, point, torque about it, ground")
        .def_property_readonly("plate_loads", arrayProperty(Field::PlateLoads, 6))
        .def_property_readonly("joint_moment", arrayProperty(Field::JointMoment, 3))
        .def_property_readonly("joint_center", arrayProperty(Field::JointCenter, 3))
        .def_property_readonly("joint_loads", arrayProperty(Field::JointLoads, 15))
        .def_property_readonly("activation", arrayProperty(Field::Activation), "static optimisation: muscles, then reserves (empty: off)")
        .def_property_readonly("actuator_force", arrayProperty(Field::ActuatorForce))
        .def_property_readonly("reactions", arrayProperty(Field::Reactions, 9),
                               "joint reactions: per row force (N), moment (N m), point (m) in its frame (empty: off)")
        .def_property_readonly("contacts", arrayProperty(Field::Contacts), "knee contact, N: <knee>_medial, <knee>_lateral")
        .def_property_readonly("gait", arrayProperty(Field::Gait, 3),
                               "per foot (Reader.feet): stance 1 / swing 0 / -1 unknown, s since its last event (-1: none), 1 if predicted (empty: off)")
        .def_property_readonly("foot_loads", arrayProperty(Field::FootLoads, 9),
                               "per foot: predicted force (N), centre of pressure (m), free moment (N m) in ground; NaN if not predicted")
        .def_property_readonly("plate_events", arrayProperty(Field::PlateEvents, 2),
                               "per plate: time (s) of its last contact's start and end, to one analog sample; NaN before any")
        .def_property_readonly("muscles_converged",
                               [](const PyFrame& f) { return (f.frame->flags & rtmsk::pipeline::kStaticOptimizationFailed) == 0; })
        .def("intact", &PyFrame::intact, "False once the pipeline reused this frame's slot: its arrays changed under you")
        .def("copy", [](const PyFrame& f) { return copyOf(f.reader, *f.frame); });

    py::class_<Reader, std::shared_ptr<Reader>>(m, "Reader")
        .def(py::init([](const std::string& instance) { return std::make_shared<Reader>(instance); }), py::arg("instance") = "rtmsk")
        .def_property_readonly("model_name", [](const Reader& r) { return r.getLabels().modelName; })
        .def_property_readonly("coordinates", [](const Reader& r) { return r.getLabels().coordinates; })
        .def_property_readonly("coordinate_units", [](const Reader& r) { return r.getLabels().coordinateUnits; })
        .def_property_readonly("forces", [](const Reader& r) { return r.getLabels().forces; })
        .def_property_readonly("force_units", [](const Reader& r) { return r.getLabels().forceUnits; })
        .def_property_readonly("joints", [](const Reader& r) { return r.getLabels().joints; })
        .def_property_readonly("markers", [](const Reader& r) { return r.getLabels().markers; })
        .def_property_readonly("plate_bodies", [](const Reader& r) { return r.getLabels().plateBodies; })
        .def_property_readonly("actuators", [](const Reader& r) { return r.getLabels().actuators; })
        .def_property_readonly("reactions", [](const Reader& r) { return r.getLabels().reactions; })
        .def_property_readonly("contacts", [](const Reader& r) { return r.getLabels().contacts; })
        .def_property_readonly("feet", [](const Reader& r) { return r.getLabels().feet; })
        .def_property_readonly("missed", &Reader::getMissed)
        .def_property_readonly("running", &Reader::isRunning)
        .def(
            "wait",
            [](std::shared_ptr<Reader> r, double timeoutS) -> py::object {
                std::uint64_t position = 0;
                const Frame* f;
                {
                    py::gil_scoped_release release;
                    f = r->peekNext(std::chrono::nanoseconds(static_cast<std::int64_t>(timeoutS * 1e9)), position);
                }
                if (!f) return py::none();
                return py::cast(PyFrame{r, nullptr, f, position});
            },
            py::arg("timeout") = 1.0, "The next frame in order (arrays view shared memory), or None after `timeout` seconds")
        .def(
            "latest",
            [](std::shared_ptr<Reader> r) -> py::object {
                const Frame* f = r->pollLatest();
                if (!f) return py::none();
                return py::cast(copyOf(r, *f));
            },
            "The newest frame (a copy), or None if nothing is new");
}
