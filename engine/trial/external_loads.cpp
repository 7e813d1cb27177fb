#include "trial/external_loads.hpp"

#include "common/error.hpp"

namespace rtmsk {

namespace {
// The three columns whose labels start with `identifier`, as OpenSim matches them.
std::vector<int> columnsFor(const Table& data, const std::string& identifier, const ExternalLoadsSpec& spec,
                            const ExternalForceSpec& f, const char* what) {
    std::vector<int> cols;
    for (std::size_t c = 0; c < data.labels.size(); ++c)
        if (data.labels[c].compare(0, identifier.size(), identifier) == 0) cols.push_back(static_cast<int>(c));
    if (cols.size() != 3)
        throw makeError(spec.file, f.line, "ExternalForce '" + f.name + "': " + what + " identifier '" + identifier + "' matches " +
                                               std::to_string(cols.size()) + " columns of " + spec.dataFile + ", it must match exactly 3");
    return cols;
}
}  // namespace

ExternalLoads::ExternalLoads(const Model* model, const ExternalLoadsSpec& spec, const Table& data) {
    if (data.time.size() < 1) throw makeError(spec.dataFile, 0, "has no rows");
    auto body = [&](const std::string& name, const ExternalForceSpec& f) {
        if (!model) return -1;
        const int b = model->findBody(name);
        if (b < 0) throw makeError(spec.file, f.line, "ExternalForce '" + f.name + "' names body '" + name + "', which the model does not have");
        return b;
    };
    std::vector<int> columns;
    for (const auto& f : spec.forces) {
        Binding bind;
        bind.prototype.body = body(f.appliedToBody, f);
        bind.prototype.forceFrame = body(f.forceExpressedInBody, f);
        if (!f.forceIdentifier.empty()) {
            bind.forceColumn = static_cast<int>(columns.size());
            for (int c : columnsFor(data, f.forceIdentifier, spec, f, "force")) columns.push_back(c);
        }
        if (!f.pointIdentifier.empty()) {
            bind.prototype.hasPoint = true;
            bind.prototype.pointFrame = body(f.pointExpressedInBody, f);
            bind.pointColumn = static_cast<int>(columns.size());
            for (int c : columnsFor(data, f.pointIdentifier, spec, f, "point")) columns.push_back(c);
        }
        if (!f.torqueIdentifier.empty()) {
            bind.torqueColumn = static_cast<int>(columns.size());
            for (int c : columnsFor(data, f.torqueIdentifier, spec, f, "torque")) columns.push_back(c);
        }
        bindings_.push_back(bind);
    }
    Eigen::MatrixXd y(data.time.size(), static_cast<Eigen::Index>(columns.size()));
    for (std::size_t k = 0; k < columns.size(); ++k) y.col(static_cast<Eigen::Index>(k)) = data.data.col(columns[k]);
    if (!y.allFinite()) throw makeError(spec.dataFile, 0, "external load columns contain NaN or non-numbers");
    data.requireIncreasingTime();
    try {
        spline_ = std::make_unique<NaturalSpline>(3, data.time, y);
    } catch (const std::invalid_argument& e) {
        throw makeError(spec.dataFile, 0, std::string("cannot interpolate the loads: ") + e.what());
    }
    firstTime_ = data.time[0];
    lastTime_ = data.time[data.time.size() - 1];
}

void ExternalLoads::calcLoads(double t, std::vector<AppliedLoad>& loads) const {
    loads.resize(bindings_.size());
    for (std::size_t i = 0; i < bindings_.size(); ++i) {
        const Binding& b = bindings_[i];
        AppliedLoad& l = loads[i];
        l = b.prototype;
        for (int a = 0; a < 3; ++a) {
            if (b.forceColumn >= 0) l.force[a] = spline_->calc(b.forceColumn + a, 0, t);
            if (b.pointColumn >= 0) l.point[a] = spline_->calc(b.pointColumn + a, 0, t);
            if (b.torqueColumn >= 0) l.torque[a] = spline_->calc(b.torqueColumn + a, 0, t);
        }
    }
}

}  // namespace rtmsk
