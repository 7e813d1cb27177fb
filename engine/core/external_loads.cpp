#include "external_loads.hpp"

#include <filesystem>

#include "error.hpp"
#include "xml_util.hpp"

namespace rtmsk {

using tinyxml2::XMLElement;

ExternalLoadsSpec readExternalLoads(const std::string& path) {
    tinyxml2::XMLDocument doc;
    xml::loadDocument(doc, path);
    const XMLElement* root = doc.RootElement();
    const XMLElement* el = std::string(root->Name()) == "ExternalLoads" ? root : root->FirstChildElement("ExternalLoads");
    if (!el) throw makeError(path, root->GetLineNum(), "no <ExternalLoads> element");
    ExternalLoadsSpec spec;
    spec.file = path;
    const std::string data = xml::childText(el, "datafile");
    if (data.empty()) throw makeError(path, el->GetLineNum(), "<ExternalLoads> names no <datafile>");
    const std::filesystem::path base = std::filesystem::absolute(path).parent_path();
    spec.dataFile = std::filesystem::path(data).is_absolute() ? data : (base / data).lexically_normal().string();
    if (const XMLElement* objs = xml::child(el, "objects"))
        for (const XMLElement* f = objs->FirstChildElement(); f; f = f->NextSiblingElement()) {
            if (std::string(f->Name()) != "ExternalForce")
                throw makeError(path, f->GetLineNum(), "<" + std::string(f->Name()) + "> in ExternalLoads is not supported");
            ExternalForceSpec s;
            s.name = xml::name(f);
            s.line = f->GetLineNum();
            s.appliedToBody = xml::childText(f, "applied_to_body");
            if (const auto v = xml::childText(f, "force_expressed_in_body"); !v.empty()) s.forceExpressedInBody = v;
            if (const auto v = xml::childText(f, "point_expressed_in_body"); !v.empty()) s.pointExpressedInBody = v;
            s.forceIdentifier = xml::childText(f, "force_identifier");
            s.pointIdentifier = xml::childText(f, "point_identifier");
            s.torqueIdentifier = xml::childText(f, "torque_identifier");
            if (s.appliedToBody.empty()) throw makeError(path, s.line, "ExternalForce '" + s.name + "' has no <applied_to_body>");
            if (s.forceIdentifier.empty() && s.torqueIdentifier.empty())
                throw makeError(path, s.line, "ExternalForce '" + s.name + "' identifies neither a force nor a torque");
            if (s.forceIdentifier.empty() && !s.pointIdentifier.empty())
                throw makeError(path, s.line, "ExternalForce '" + s.name + "' gives a point but no force");
            spec.forces.push_back(s);
        }
    return spec;
}

AppliedLoad makePlateLoad(int body, const Eigen::Vector3d& origin, const Eigen::Vector3d& force, const Eigen::Vector3d& moment) {
    AppliedLoad l;
    l.body = body;
    l.force = force;
    l.hasPoint = true;
    l.point = origin;
    l.torque = moment;
    return l;
}

CenterOfPressure calcCenterOfPressure(const Eigen::Vector3d& origin, const Eigen::Vector3d& F, const Eigen::Vector3d& M,
                                      double minVerticalForce, const CenterOfPressure& previous) {
    CenterOfPressure cop;
    if (!(std::abs(F.y()) >= minVerticalForce)) {
        cop.point = previous.valid || previous.point != Eigen::Vector3d::Zero() ? previous.point : origin;
        return cop;
    }
    // M = r x F + T e_y with r = (rx, 0, rz) on the plate surface.
    const double rx = M.z() / F.y(), rz = -M.x() / F.y();
    cop.point = origin + Eigen::Vector3d(rx, 0.0, rz);
    cop.freeTorque = M.y() - (rz * F.x() - rx * F.z());
    cop.valid = true;
    return cop;
}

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
