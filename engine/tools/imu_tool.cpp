#include "tools/imu_tool.hpp"

#include <Eigen/Eigenvalues>
#include <tinyxml2.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "common/error.hpp"
#include "multibody/kinematics.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk {

using tinyxml2::XMLElement;

Eigen::Matrix3d makeSensorToOpenSim(const Eigen::Vector3d& a) {
    return (Eigen::AngleAxisd(a.z(), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(a.y(), Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(a.x(), Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
}

GroundOrientations toGroundOrientations(const QuaternionTable& table, const Eigen::Matrix3d& R_GW) {
    GroundOrientations g;
    g.sensors = table.table.labels;
    g.time = table.table.time;
    g.R_GS.reserve(table.orientations.size());
    for (const auto& q : table.orientations)
        g.R_GS.push_back(std::isnan(q.w()) ? Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN()) : Eigen::Matrix3d(R_GW * q.toRotationMatrix()));
    return g;
}

namespace {

int findSensor(const GroundOrientations& g, const std::string& name) {
    for (std::size_t i = 0; i < g.sensors.size(); ++i)
        if (g.sensors[i] == name) return static_cast<int>(i);
    return -1;
}

// The model's base body: the child of the first joint whose parent is ground.
int findBaseBody(const Model& model) {
    for (const auto& j : model.joints)
        if (j.parentBody == 0) return j.childBody;
    throw Error(model.sourceFile + ": no joint has ground as its parent, so there is no base body for heading correction");
}

KinematicsData calcDefaultPose(const Model& model) {
    KinematicsData k(model);
    Eigen::VectorXd q = model.getDefaultQ();
    model.applyCouplers(q);
    calcPositionKinematics(model, k, q, false);
    return k;
}

Eigen::Vector3d toBodyFixedXYZ(const Eigen::Matrix3d& R) {
    const double b = std::asin(std::clamp(R(0, 2), -1.0, 1.0));
    return {std::atan2(-R(1, 2), R(2, 2)), b, std::atan2(-R(0, 1), R(0, 0))};
}

std::string formatNumbers(const Eigen::Vector3d& v) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g", v.x(), v.y(), v.z());
    return buf;
}

XMLElement* childOrNew(tinyxml2::XMLDocument& doc, XMLElement* parent, const char* tag) {
    if (XMLElement* c = parent->FirstChildElement(tag)) return c;
    return parent->InsertEndChild(doc.NewElement(tag))->ToElement();
}

}  // namespace

double calcHeadingCorrection(const Model& model, const Eigen::Matrix3d& R, const std::string& axisName) {
    std::string axis = axisName;
    const double sign = axis.front() == '-' ? -1.0 : 1.0;
    if (axis.front() == '-' || axis.front() == '+') axis.erase(0, 1);
    const int column = (axis == "x" || axis == "X") ? 0 : (axis == "y" || axis == "Y") ? 1 : 2;
    const Eigen::Vector3d heading = sign * R.col(column);
    const Eigen::Vector3d baseX = calcDefaultPose(model).X_GB[static_cast<std::size_t>(findBaseBody(model))].R.col(0);
    double angle = std::acos(std::clamp(heading.dot(baseX), -1.0, 1.0));
    if (baseX.cross(heading).y() > 0) angle = -angle;
    return angle;
}

Eigen::Quaterniond calcQuaternionMean(const std::vector<Eigen::Quaterniond>& samples, double* spread) {
    if (samples.empty()) throw Error("no orientation to average");
    Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
    for (const auto& q : samples) M += q.coeffs() * q.coeffs().transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(M);
    Eigen::Quaterniond mean;
    mean.coeffs() = eig.eigenvectors().col(3).normalized();  // eigenvalues ascending
    if (mean.w() < 0) mean.coeffs() = -mean.coeffs();
    if (spread) {
        *spread = 0;
        for (const auto& q : samples) *spread = std::max(*spread, 2 * std::acos(std::min(1.0, std::abs(mean.coeffs().dot(q.coeffs())))));
    }
    return mean;
}

ImuPlacerResult placeImus(const Model& model, const std::vector<std::string>& sensors, std::vector<Eigen::Matrix3d> R_GS,
                          const std::string& baseImu, const std::string& headingAxis) {
    ImuPlacerResult result;
    if (!baseImu.empty() && !headingAxis.empty()) {
        const auto base = std::find(sensors.begin(), sensors.end(), baseImu);
        if (base == sensors.end()) throw Error("no orientation for the base IMU '" + baseImu + "'");
        const Eigen::Matrix3d& R = R_GS[static_cast<std::size_t>(base - sensors.begin())];
        if (R.hasNaN()) throw Error("the base IMU '" + baseImu + "' has no orientation to calibrate from");
        result.headingCorrection = calcHeadingCorrection(model, R, headingAxis);
        const Eigen::Matrix3d turn = Eigen::AngleAxisd(result.headingCorrection, Eigen::Vector3d::UnitY()).toRotationMatrix();
        for (auto& r : R_GS) r = turn * r;
    }
    const KinematicsData pose = calcDefaultPose(model);
    for (std::size_t s = 0; s < sensors.size(); ++s) {
        const std::string& name = sensors[s];
        const auto suffix = name.rfind("_imu");
        const int body = suffix == std::string::npos ? -1 : model.findBody(name.substr(0, suffix));
        if (body <= 0) {
            result.unmatched.push_back(name);
            continue;
        }
        if (R_GS[s].hasNaN()) throw Error("IMU '" + name + "' has no orientation to calibrate from");
        Imu imu;
        imu.name = name;
        imu.body = body;
        imu.X_BS.p = model.bodies[static_cast<std::size_t>(body)].massCenter;
        for (const auto& existing : model.imus)
            if (existing.name == name && existing.body == body) imu.X_BS.p = existing.X_BS.p;
        imu.X_BS.R = pose.X_GB[static_cast<std::size_t>(body)].R.transpose() * R_GS[s];
        result.imus.push_back(imu);
    }
    if (result.imus.empty()) throw Error("no sensor names a body of " + model.sourceFile + " as <body>_imu");
    return result;
}

ImuPlacerResult runImuPlacer(const Model& model, const ImuPlacerSetup& setup) {
    const QuaternionTable table = readQuaternionTable(setup.orientationsFile);
    const GroundOrientations g = toGroundOrientations(table, makeSensorToOpenSim(setup.sensorToOpenSim));
    std::vector<Eigen::Matrix3d> first(g.sensors.size());
    for (std::size_t s = 0; s < g.sensors.size(); ++s) first[s] = g.at(0, s);
    try {
        return placeImus(model, g.sensors, first, setup.baseImuLabel, setup.baseHeadingAxis);
    } catch (const Error& e) {
        throw makeError(setup.orientationsFile, table.table.rowLines.at(0), std::string("calibration row: ") + e.what());
    }
}

void writeCalibratedModel(const std::string& modelFile, const std::vector<Imu>& imus, const Model& model, const std::string& outputFile) {
    tinyxml2::XMLDocument doc;
    xml::loadDocument(doc, modelFile);
    XMLElement* root = doc.RootElement();
    XMLElement* m = std::string(root->Name()) == "Model" ? root : root->FirstChildElement("Model");
    if (!m) throw makeError(modelFile, root->GetLineNum(), "no <Model> element");
    XMLElement* bodies = m->FirstChildElement("BodySet") ? m->FirstChildElement("BodySet")->FirstChildElement("objects") : nullptr;
    if (!bodies || !m->FirstChildElement("JointSet"))
        throw makeError(modelFile, m->GetLineNum(), "only OpenSim 4 model files can be calibrated (this one has no <JointSet>); open and save it in OpenSim 4 first");
    XMLElement* componentSet = childOrNew(doc, m, "ComponentSet");
    if (!componentSet->Attribute("name")) componentSet->SetAttribute("name", "componentset");
    XMLElement* components = childOrNew(doc, componentSet, "objects");
    for (const Imu& imu : imus) {
        const std::string& bodyName = model.bodies[static_cast<std::size_t>(imu.body)].name;
        XMLElement* body = nullptr;
        for (XMLElement* b = bodies->FirstChildElement("Body"); b && !body; b = b->NextSiblingElement("Body"))
            if (xml::name(b) == bodyName) body = b;
        if (!body) throw makeError(modelFile, bodies->GetLineNum(), "no <Body name=\"" + bodyName + "\">");
        XMLElement* owned = childOrNew(doc, body, "components");
        XMLElement* frame = nullptr;
        for (XMLElement* f = owned->FirstChildElement("PhysicalOffsetFrame"); f && !frame; f = f->NextSiblingElement("PhysicalOffsetFrame"))
            if (xml::name(f) == imu.name) frame = f;
        if (!frame) {
            frame = owned->InsertEndChild(doc.NewElement("PhysicalOffsetFrame"))->ToElement();
            frame->SetAttribute("name", imu.name.c_str());
            childOrNew(doc, frame, "socket_parent")->SetText("..");
        }
        childOrNew(doc, frame, "translation")->SetText(formatNumbers(imu.X_BS.p).c_str());
        childOrNew(doc, frame, "orientation")->SetText(formatNumbers(toBodyFixedXYZ(imu.X_BS.R)).c_str());
        bool listed = false;
        for (XMLElement* c = components->FirstChildElement("IMU"); c && !listed; c = c->NextSiblingElement("IMU")) listed = xml::name(c) == imu.name;
        if (!listed) {
            XMLElement* c = components->InsertEndChild(doc.NewElement("IMU"))->ToElement();
            c->SetAttribute("name", imu.name.c_str());
            childOrNew(doc, c, "socket_frame")->SetText(("/bodyset/" + bodyName + "/" + imu.name).c_str());
        }
    }
    if (const auto dir = std::filesystem::path(outputFile).parent_path(); !dir.empty()) std::filesystem::create_directories(dir);
    if (doc.SaveFile(outputFile.c_str()) != tinyxml2::XML_SUCCESS) throw makeError(outputFile, 0, "cannot write the calibrated model");
}

ImuIkResult runImuIk(const Model& model, const ImuIkSetup& setup, std::vector<std::string>* warnings) {
    if (model.imus.empty()) throw Error(model.sourceFile + " has no IMUs: calibrate it first (rtmsk imu place)");
    const QuaternionTable table = readQuaternionTable(setup.orientationsFile);
    const GroundOrientations g = toGroundOrientations(table, makeSensorToOpenSim(setup.sensorToOpenSim));
    std::vector<int> imus(model.imus.size());
    for (std::size_t i = 0; i < imus.size(); ++i) imus[i] = static_cast<int>(i);
    std::stable_sort(imus.begin(), imus.end(), [&](int a, int b) { return model.imus[static_cast<std::size_t>(a)].body < model.imus[static_cast<std::size_t>(b)].body; });
    std::vector<OrientationTask> tasks;
    std::vector<std::size_t> column;
    ImuIkResult r;
    for (int i : imus) {
        const std::string& name = model.imus[static_cast<std::size_t>(i)].name;
        const int c = findSensor(g, name);
        if (c < 0) {
            if (warnings) warnings->push_back(setup.orientationsFile + " has no column for the model's IMU '" + name + "'; it is not tracked");
            continue;
        }
        OrientationTask t;
        t.imu = i;
        for (const auto& [sensor, weight] : setup.weights)
            if (sensor == name) t.weight = weight;
        tasks.push_back(t);
        column.push_back(static_cast<std::size_t>(c));
        r.sensors.push_back(name);
    }
    if (tasks.empty()) throw makeError(setup.orientationsFile, 0, "no column names an IMU of " + model.sourceFile);
    IkSettings settings;
    settings.accuracy = setup.accuracy;
    const IkProblem problem(model, {}, {}, settings, tasks);
    IkWorkspace ws(problem);
    std::vector<Eigen::Index> rows;
    for (Eigen::Index i = 0; i < g.time.size(); ++i)
        if (!setup.timeRange || (g.time[i] >= setup.timeRange->first && g.time[i] <= setup.timeRange->second)) rows.push_back(i);
    if (rows.empty()) throw makeError(setup.orientationsFile, 0, "no row within the time range");
    const auto frames = static_cast<Eigen::Index>(rows.size());
    r.time.resize(frames);
    r.q.resize(frames, model.getNumCoordinates());
    r.orientationError.resize(frames, static_cast<Eigen::Index>(tasks.size()));
    r.objective.resize(frames);
    r.iterations.resize(frames);
    const Eigen::Matrix3Xd noMarkers(3, 0);
    const Eigen::VectorXd noTargets(0);
    std::vector<Eigen::Matrix3d> measured(tasks.size());
    for (Eigen::Index f = 0; f < frames; ++f) {
        for (std::size_t k = 0; k < tasks.size(); ++k) measured[k] = g.at(rows[static_cast<std::size_t>(f)], column[k]);
        const auto t0 = std::chrono::steady_clock::now();
        ws.setFrameTime(g.time[rows[static_cast<std::size_t>(f)]]);
        const IkFrameResult& res = solveIkFrame(problem, ws, noMarkers, noTargets, measured);
        r.solveSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        r.time[f] = g.time[rows[static_cast<std::size_t>(f)]];
        r.q.row(f) = res.q.transpose();
        r.orientationError.row(f) = res.orientationError.transpose();
        r.objective[f] = res.objective;
        r.iterations[f] = res.iterations;
        r.unconverged += res.converged ? 0 : 1;
    }
    return r;
}

Table makeOrientationErrorsTable(const ImuIkResult& r) {
    Table t;
    t.title = "OrientationErrors";
    t.labels = r.sensors;
    t.time = r.time;
    t.data = r.orientationError;
    return t;
}

}  // namespace rtmsk
