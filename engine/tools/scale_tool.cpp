#include "tools/scale_tool.hpp"

#include <tinyxml2.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "common/error.hpp"
#include "io/table_io.hpp"
#include "io/trc_io.hpp"
#include "multibody/geometry_path.hpp"
#include "multibody/kinematics.hpp"
#include "parsers/osim/osim_document.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "parsers/xml_util.hpp"
#include "tools/ik_tool.hpp"
#include "tools/tool_support.hpp"

namespace rtmsk {

using tinyxml2::XMLElement;
using xml::firstChild;
using xml::forEachChild;
using xml::objectsOf;
using xml::setNumber;
using xml::setNumbers;
using xml::setVec3;
namespace fs = std::filesystem;

namespace {

// ---- static trials -----------------------------------------------------------------
// OpenSim's MarkerData::findFrameRange: from the last frame at or before the
// start to the first frame at or after the end, inclusive.
// A <time_range> that misses the static trial altogether is a mistake
// (another trial, minutes for seconds), not something to narrow: refused.
void refuseRangeOutsideTrial(const std::string& setupFile, const char* element, std::pair<double, double> range, const MarkerTrajectories& trial) {
    const double first = trial.time[0], last = trial.time[trial.getNumFrames() - 1];
    if (range.first < 0 && range.second < 0) return;
    if (range.first > last || range.second < first || range.first > range.second)
        throw makeError(setupFile, 0, std::string("<") + element + "><time_range> " + text::formatShortest(range.first) + " " +
                                          text::formatShortest(range.second) + " s lies outside the static trial " + trial.sourceFile + " (" +
                                          text::formatShortest(first) + " to " + text::formatShortest(last) + " s)");
}

std::pair<int, int> findFrameRange(const Eigen::VectorXd& time, double start, double end) {
    constexpr double kSlack = 1e-15;
    const int n = static_cast<int>(time.size());
    int first = 0, last = n - 1;
    for (int i = n - 1; i >= 0; --i)
        if (time[i] <= start + kSlack) {
            first = i;
            break;
        }
    for (int i = first; i < n; ++i)
        if (time[i] >= end - kSlack) {
            last = i;
            break;
        }
    return {first, last};
}

// ---- measurements (ModelScaler) --------------------------------------------------------
Eigen::VectorXd getAssembledDefaultQ(const Model& model) {
    Eigen::VectorXd q = model.getDefaultQ();
    model.applyCouplers(q);
    return q;
}

MeasurementResult takeMeasurement(const MeasurementSpec& spec, const Model& model, const KinematicsData& pose,
                                  const MarkerTrajectories& trial, std::pair<int, int> frames) {
    MeasurementResult r;
    r.name = spec.name;
    if (spec.markerPairs.empty()) {
        r.whyNotUsed = "it has no marker pairs";
        return r;
    }
    double sum = 0;
    for (const auto& [a, b] : spec.markerPairs) {
        MeasurementResult::Pair pair{a, b, 0, 0};
        const int ma = model.findMarker(a), mb = model.findMarker(b);
        if (ma < 0 || mb < 0) {
            r.whyNotUsed = "the model has no marker '" + (ma < 0 ? a : b) + "'";
            return r;
        }
        const int ta = trial.findMarker(a), tb = trial.findMarker(b);
        if (ta < 0 || tb < 0) {
            r.whyNotUsed = trial.sourceFile + " has no marker '" + (ta < 0 ? a : b) + "'";
            return r;
        }
        pair.modelDistance = (calcMarkerLocation(model, pose, ma) - calcMarkerLocation(model, pose, mb)).norm();
        int missing = 0;
        for (int f = frames.first; f <= frames.second; ++f) {
            const double d = (trial.xyz.row(f).segment<3>(3 * ta) - trial.xyz.row(f).segment<3>(3 * tb)).norm();
            if (std::isnan(d)) ++missing;
            pair.measuredDistance += d;
        }
        if (missing > 0) {
            r.whyNotUsed = "marker '" + a + "' or '" + b + "' is missing in " + std::to_string(missing) + " frame(s) of the time range";
            return r;
        }
        pair.measuredDistance /= (frames.second - frames.first + 1);
        if (!(pair.modelDistance > 0)) {
            r.whyNotUsed = "markers '" + a + "' and '" + b + "' coincide on the model";
            return r;
        }
        sum += pair.measuredDistance / pair.modelDistance;
        r.pairs.push_back(pair);
    }
    r.factor = sum / static_cast<double>(spec.markerPairs.size());
    r.used = true;
    return r;
}

// ---- scaling the document (Model::scale) --------------------------------------------------
using FactorMap = std::map<std::string, Eigen::Vector3d>;

Eigen::Vector3d getFactors(const FactorMap& factors, const std::string& body) {
    const auto it = factors.find(body);
    return it == factors.end() ? Eigen::Vector3d::Ones() : it->second;
}

void scaleVectorElement(const xml::Source& src, XMLElement* el, const Eigen::Vector3d& s) {
    if (!el || xml::text(el).empty()) return;
    setVec3(el, xml::vec3(src, el).cwiseProduct(s));
}

// OpenSim's MultiplierFunction wrapping: an existing multiplier's scale is
// multiplied, anything else is moved inside a new one.
void scaleFunctionElement(const xml::Source& src, tinyxml2::XMLDocument& doc, XMLElement* fn, double factor) {
    if (std::string(fn->Name()) == "MultiplierFunction") {
        XMLElement* scale = fn->FirstChildElement("scale");
        if (!scale) scale = static_cast<XMLElement*>(fn->InsertEndChild(doc.NewElement("scale")));
        setNumber(scale, (xml::text(scale).empty() ? 1.0 : xml::number(src, scale)) * factor);
        return;
    }
    XMLElement* parent = fn->Parent()->ToElement();
    XMLElement* multiplier = doc.NewElement("MultiplierFunction");
    if (const char* n = fn->Attribute("name"); n && std::string(n) == "function") {
        multiplier->SetAttribute("name", "function");
        fn->DeleteAttribute("name");
    }
    if (const auto* prev = fn->PreviousSibling()) parent->InsertAfterChild(const_cast<tinyxml2::XMLNode*>(prev), multiplier);
    else parent->InsertFirstChild(multiplier);
    XMLElement* holder = doc.NewElement("function");
    multiplier->InsertEndChild(holder);
    holder->InsertEndChild(fn);  // moves it
    XMLElement* scale = doc.NewElement("scale");
    setNumber(scale, factor);
    multiplier->InsertEndChild(scale);
}

// CustomJoint's translations scale with the parent's factors along their
// axis; a translation that is a degree of freedom (LinearFunction 1, 0) does not.
void scaleSpatialTransform(const xml::Source& src, tinyxml2::XMLDocument& doc, XMLElement* st, const Eigen::Vector3d& s) {
    forEachChild(st, [&](XMLElement* axis) {
        const std::string name = xml::name(axis);
        if (std::string(axis->Name()) != "TransformAxis" || name.rfind("translation", 0) != 0) return;
        XMLElement* fn = nullptr;
        if (XMLElement* wrapper = axis->FirstChildElement("function")) fn = wrapper->FirstChildElement();
        else
            forEachChild(axis, [&](XMLElement* c) {
                if (!fn && xml::name(c) == "function") fn = c;
            });
        if (!fn) return;  // none: a degree of freedom (coordinate) or the constant 0
        if (std::string(fn->Name()) == "LinearFunction") {
            const auto c = xml::doubles(src, fn->FirstChildElement("coefficients"));
            if (c.size() == 2 && c[0] == 1.0 && c[1] == 0.0) return;
        }
        const Eigen::Vector3d a = xml::childVec3(src, axis, "axis", Eigen::Vector3d::UnitX()).cwiseAbs();
        scaleFunctionElement(src, doc, fn, a.dot(s));
    });
}

// The body's mass and inertia as the file stores them (4.x <inertia>, or the
// legacy inertia_xx ... elements), held until the masses are renormalised.
struct BodyInertial {
    XMLElement* element = nullptr;
    std::string name;
    double mass = 0;
    Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
    bool legacyInertia = false;
};

BodyInertial readInertial(const xml::Source& src, XMLElement* b) {
    BodyInertial bi;
    bi.element = b;
    bi.name = xml::name(b);
    bi.mass = xml::childNumber(src, b, "mass", 0.0);
    if (const auto* in = b->FirstChildElement("inertia")) {
        const auto v = xml::doubles(src, in);
        if (v.size() != 6) throw xml::errorAt(src, in, "<inertia> of body '" + bi.name + "' needs 6 numbers");
        bi.inertia << v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2];
    } else {
        bi.legacyInertia = true;
        const double xx = xml::childNumber(src, b, "inertia_xx", 1), yy = xml::childNumber(src, b, "inertia_yy", 1),
                     zz = xml::childNumber(src, b, "inertia_zz", 1), xy = xml::childNumber(src, b, "inertia_xy", 0),
                     xz = xml::childNumber(src, b, "inertia_xz", 0), yz = xml::childNumber(src, b, "inertia_yz", 0);
        bi.inertia << xx, xy, xz, xy, yy, yz, xz, yz, zz;
    }
    return bi;
}

void writeInertial(tinyxml2::XMLDocument& doc, const BodyInertial& bi) {
    auto upd = [&](const char* tag) {
        XMLElement* e = bi.element->FirstChildElement(tag);
        if (!e) e = static_cast<XMLElement*>(bi.element->InsertEndChild(doc.NewElement(tag)));
        return e;
    };
    setNumber(upd("mass"), bi.mass);
    const Eigen::Matrix3d& I = bi.inertia;
    if (bi.legacyInertia) {
        setNumber(upd("inertia_xx"), I(0, 0));
        setNumber(upd("inertia_yy"), I(1, 1));
        setNumber(upd("inertia_zz"), I(2, 2));
        setNumber(upd("inertia_xy"), I(0, 1));
        setNumber(upd("inertia_xz"), I(0, 2));
        setNumber(upd("inertia_yz"), I(1, 2));
    } else {
        const double v[6] = {I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2)};
        setNumbers(upd("inertia"), v, 6);
    }
}

// OpenSim's Body::scaleInertialProperties: equal factors scale the inertia by
// the square (and the mass by the cube when masses scale); unequal factors
// treat the body as a cylinder along its smallest principal moment.
void scaleInertial(BodyInertial& bi, const Eigen::Vector3d& s, bool scaleMass) {
    const double unscaledMass = bi.mass;
    const double massFactor = std::abs(s[0] * s[1] * s[2]);
    if (scaleMass) bi.mass *= massFactor;
    Eigen::Matrix3d I = bi.inertia;
    auto equal = [](double a, double b) { return std::abs(a - b) <= 1e-14 * std::max({1.0, std::abs(a), std::abs(b)}); };
    if (bi.mass <= std::numeric_limits<double>::epsilon()) {
        I.setZero();
    } else if (equal(s[0], s[1]) && equal(s[1], s[2])) {
        if (scaleMass) I *= massFactor;
        I *= s[0] * s[0];
    } else {
        int axis = I(0, 0) <= I(1, 1) ? (I(0, 0) <= I(2, 2) ? 0 : 2) : (I(1, 1) <= I(2, 2) ? 1 : 2);
        double term = 2.0 * I(axis, axis) / unscaledMass;
        const double radius = term < 0 ? 0 : std::sqrt(term);
        const int other = axis == 0 ? 1 : 0;
        term = 12.0 * (I(other, other) - 0.25 * unscaledMass * radius * radius) / unscaledMass;
        double length = term < 0 ? 0 : std::sqrt(term);
        length *= s[axis];
        const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
        const double radSqr = radius * s[std::min(a1, a2)] * radius * s[std::max(a1, a2)];
        for (int k = 0; k < 3; ++k)
            I(k, k) = k == axis ? 0.5 * bi.mass * radSqr : bi.mass * (length * length / 12.0 + 0.25 * radSqr);
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c)
                if (r != c) I(r, c) *= s[r] * s[c] * (scaleMass ? massFactor : 1.0);
    }
    bi.inertia = I;
}

// OpenSim's WrapObject scaling: the translation with the body's factors; the
// dimensions with the factors seen along the object's own axes.
void scaleWrapObject(const xml::Source& src, XMLElement* w, const Eigen::Vector3d& s, std::vector<std::string>& warnings) {
    scaleVectorElement(src, w->FirstChildElement("translation"), s);
    const Eigen::Matrix3d R = rotationBodyFixedXYZ(xml::childVec3(src, w, "xyz_body_rotation"));
    Eigen::Vector3d local;
    for (int k = 0; k < 3; ++k) local[k] = R.col(k).cwiseProduct(s).norm();
    auto scaleNumber = [&](const char* tag, double f) {
        if (XMLElement* e = w->FirstChildElement(tag); e && !xml::text(e).empty()) setNumber(e, xml::number(src, e) * f);
    };
    const std::string type = w->Name();
    if (type == "WrapCylinder") {
        scaleNumber("radius", 0.5 * (local[0] + local[1]));
        scaleNumber("length", local[2]);
    } else if (type == "WrapSphere") {
        scaleNumber("radius", local.mean());
    } else if (type == "WrapEllipsoid") {
        scaleVectorElement(src, w->FirstChildElement("dimensions"), local);
    } else if (type == "WrapTorus") {
        scaleNumber("inner_radius", local.mean());
        scaleNumber("outer_radius", local.mean());
    } else {
        warnings.push_back("wrap object '" + xml::name(w) + "' (" + type + ") was moved with its body but its size was not scaled");
    }
}

void scaleGeometry(const xml::Source& src, XMLElement* owner, const Eigen::Vector3d& s) {
    if (XMLElement* vo = owner->FirstChildElement("VisibleObject")) scaleVectorElement(src, vo->FirstChildElement("scale_factors"), s);
    forEachChild(owner->FirstChildElement("attached_geometry"),
                 [&](XMLElement* g) { scaleVectorElement(src, g->FirstChildElement("scale_factors"), s); });
}

void scaleDocument(OsimDocument& md, const FactorMap& factors, bool preserveMassDistribution, double subjectMass,
                   std::vector<BodyInertial>& inertials, std::vector<std::string>& warnings) {
    const xml::Source& src = md.getSource();
    auto& doc = md.upd();
    XMLElement* model = md.updModel();
    forEachChild(objectsOf(firstChild(model, "BodySet")), [&](XMLElement* b) {
        const std::string name = xml::name(b);
        const Eigen::Vector3d s = getFactors(factors, name);
        scaleVectorElement(src, b->FirstChildElement("mass_center"), s);
        scaleGeometry(src, b, s);
        forEachChild(objectsOf(b->FirstChildElement("WrapObjectSet")), [&](XMLElement* w) { scaleWrapObject(src, w, s, warnings); });
        if (name != "ground") {
            BodyInertial bi = readInertial(src, b);
            scaleInertial(bi, s, !preserveMassDistribution);
            inertials.push_back(bi);
        }
        // Legacy layout: the joint to the parent lives in the child body.
        const XMLElement* wrapper = b->FirstChildElement("Joint");
        XMLElement* j = wrapper ? const_cast<XMLElement*>(wrapper)->FirstChildElement() : nullptr;
        if (!j) return;
        const Eigen::Vector3d sp = getFactors(factors, xml::childText(j, "parent_body"));
        scaleVectorElement(src, j->FirstChildElement("location_in_parent"), sp);
        scaleVectorElement(src, j->FirstChildElement("location"), s);
        if (XMLElement* st = j->FirstChildElement("SpatialTransform")) scaleSpatialTransform(src, doc, st, sp);
    });
    forEachChild(objectsOf(firstChild(model, "JointSet")), [&](XMLElement* j) {
        const std::string joint = xml::name(j);
        forEachChild(j->FirstChildElement("frames"), [&](XMLElement* f) {
            const Eigen::Vector3d s = getFactors(factors, md.findBaseBody(xml::childText(f, "socket_parent"), joint));
            scaleVectorElement(src, f->FirstChildElement("translation"), s);
            scaleGeometry(src, f, s);
        });
        if (XMLElement* st = j->FirstChildElement("SpatialTransform"))
            scaleSpatialTransform(src, doc, st, getFactors(factors, md.findBaseBody(xml::childText(j, "socket_parent_frame"), joint)));
    });
    forEachChild(objectsOf(firstChild(model, "MarkerSet")), [&](XMLElement* m) {
        scaleVectorElement(src, m->FirstChildElement("location"), getFactors(factors, md.findElementBody(m)));
    });
    forEachChild(objectsOf(firstChild(model, "ForceSet")), [&](XMLElement* force) {
        XMLElement* gp = force->FirstChildElement("GeometryPath");
        forEachChild(objectsOf(gp ? gp->FirstChildElement("PathPointSet") : nullptr), [&](XMLElement* p) {
            const Eigen::Vector3d s = getFactors(factors, md.findElementBody(p));
            scaleVectorElement(src, p->FirstChildElement("location"), s);
            static const char* kLocations[3] = {"x_location", "y_location", "z_location"};
            for (int k = 0; k < 3; ++k)
                if (XMLElement* holder = p->FirstChildElement(kLocations[k]); holder && holder->FirstChildElement())
                    scaleFunctionElement(src, doc, holder->FirstChildElement(), s[k]);
        });
    });
    // Masses: each body's inertial properties first, then all masses by one
    // factor to the subject's mass (OpenSim's order).
    if (subjectMass > 0) {
        double total = 0;
        for (const auto& bi : inertials) total += bi.mass;
        if (total > 0)
            for (auto& bi : inertials) {
                bi.mass *= subjectMass / total;
                bi.inertia *= subjectMass / total;
            }
    }
    for (const auto& bi : inertials) writeInertial(doc, bi);
}

// Muscle::postScale and its kin: the path's length change in the default pose
// scales the lengths that are properties of the path.
int rescalePathLengths(OsimDocument& md, const Model& before, const Model& after, ScaleToolResult& result) {
    const Eigen::VectorXd q0 = getAssembledDefaultQ(before), q1 = getAssembledDefaultQ(after);
    KinematicsData k0(before), k1(after);
    calcPositionKinematics(before, k0, q0, false);
    calcPositionKinematics(after, k1, q1, false);
    const xml::Source& src = md.getSource();
    int count = 0;
    forEachChild(objectsOf(firstChild(md.updModel(), "ForceSet")), [&](XMLElement* force) {
        const std::string name = xml::name(force);
        const int p0 = before.findPath(name), p1 = after.findPath(name);
        if (p0 < 0 || p1 < 0) {
            // A path the loader left out (a wrap shape or path point we do not compute) keeps its lengths: say so.
            if (force->FirstChildElement("GeometryPath"))
                result.warnings.push_back("'" + name + "': its path is not computed (see the load warnings), so its fibre and tendon lengths were not rescaled");
            return;
        }
        const double l0 = calcPathLength(before, before.paths[p0], k0, q0), l1 = calcPathLength(after, after.paths[p1], k1, q1);
        if (!(l0 > 0)) return;
        const double ratio = l1 / l0;
        bool changed = false;
        for (const char* tag : {"optimal_fiber_length", "tendon_slack_length", "resting_length"})
            if (XMLElement* e = force->FirstChildElement(tag); e && !xml::text(e).empty()) {
                setNumber(e, xml::number(src, e) * ratio);
                changed = true;
            }
        if (changed) ++count;
    });
    return count;
}

std::string outputPath(const ScaleToolOptions& options, const std::string& fromSetup) {
    if (fromSetup.empty() || options.outputDirectory.empty()) return fromSetup;
    return (fs::path(options.outputDirectory) / fs::path(fromSetup).filename()).string();
}

// ---- marker placement (MarkerPlacer) ----------------------------------------------------
void placeMarkers(const ScaleSetup& setup, const ScaleToolOptions& options, OsimDocument& md, ScaleToolResult& result) {
    const std::string trialFile = options.staticTrialFile.empty() ? setup.placerMarkerFile : options.staticTrialFile;
    if (trialFile.empty()) throw makeError(setup.setupFile, 0, "<MarkerPlacer> is applied but names no <marker_file>");
    const MarkerTrajectories trial = readTrc(trialFile);
    if (trial.getNumFrames() == 0) throw makeError(trialFile, 0, "the static trial has no frames");
    // As OpenSim does: a time range beyond the data is narrowed to it (one outside it is refused).
    refuseRangeOutsideTrial(setup.setupFile, "MarkerPlacer", setup.placerTimeRange, trial);
    double t0 = setup.placerTimeRange.first, t1 = setup.placerTimeRange.second;
    if (t0 < 0 && t1 < 0) t0 = t1 = trial.time[0];
    t0 = std::max(t0, trial.time[0]);
    t1 = std::min(t1, trial.time[trial.getNumFrames() - 1]);
    const auto [first, last] = findFrameRange(trial.time, t0, t1);

    // OpenSim deletes the model's markers the static trial does not have.
    std::set<std::string> inTrial(trial.names.begin(), trial.names.end());
    if (XMLElement* objs = md.updSetObjects("MarkerSet", false))
        for (XMLElement* m = objs->FirstChildElement("Marker"); m;) {
            XMLElement* next = m->NextSiblingElement("Marker");
            if (!inTrial.count(xml::name(m))) {
                result.warnings.push_back("marker '" + xml::name(m) + "' is not in " + trialFile + ": deleted from the model (as OpenSim does)");
                objs->DeleteChild(m);
            }
            m = next;
        }
    const Model model = md.load();

    // The IK sees the plain mean of the frames (a marker missing in any of
    // them is missing); the markers move to the mean of the frames that have them.
    const int nm = static_cast<int>(trial.names.size());
    MarkerTrajectories pose;
    pose.sourceFile = trialFile;
    pose.names = trial.names;
    pose.units = "m";
    pose.time = Eigen::VectorXd::Constant(1, t0);
    pose.xyz = trial.xyz.middleRows(first, last - first + 1).colwise().mean();
    Eigen::VectorXd visibleMean = Eigen::VectorXd::Constant(3 * nm, std::numeric_limits<double>::quiet_NaN());
    for (int m = 0; m < nm; ++m) {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        int n = 0;
        double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
        for (int f = first; f <= last; ++f) {
            const Eigen::Vector3d x = trial.xyz.row(f).segment<3>(3 * m);
            if (!x.allFinite()) continue;
            sum += x;
            ++n;
            for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], x[k]), hi[k] = std::max(hi[k], x[k]);
        }
        if (n > 0) visibleMean.segment<3>(3 * m) = sum / n;
        const double movedMm = 1e3 * std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
        if (n > 0 && setup.maxMarkerMovement > 0 && movedMm > setup.maxMarkerMovement)
            result.warnings.push_back("marker '" + trial.names[m] + "' moved " + std::to_string(movedMm) + " mm in the averaged frames (limit " +
                                      std::to_string(setup.maxMarkerMovement) + ")");
    }

    IkTrialOptions ik;
    ik.tasks = setup.placerTasks;
    // Converged far past OpenSim's assembler, which stops short of the
    // optimum on this problem's flat directions (README: "Scaling").
    ik.settings.accuracy = 1e-10;
    ik.settings.maxIterationsFirstFrame = 5000;
    ik.minMarkers = 0;
    Table coordinates;
    if (!setup.placerCoordinateFile.empty()) {
        coordinates = readTable(setup.placerCoordinateFile);
        ik.coordinateFile = &coordinates;
    }
    Eigen::MatrixXd q;
    if (options.staticPose.size() > 0) {
        if (options.staticPose.size() != model.getNumCoordinates())
            throw Error("the given static pose has " + std::to_string(options.staticPose.size()) + " coordinates; the model has " +
                        std::to_string(model.getNumCoordinates()));
        q = options.staticPose.transpose();
    } else {
        const IkTrialResult solved = runIkTrial(model, pose, ik, {}, &result.warnings);
        if (!solved.converged[0]) result.warnings.push_back("the static-pose IK did not converge; the markers are placed from its last iterate");
        q = solved.q;
    }
    result.staticPose = q.row(0).transpose();
    {
        // The fit before the markers move, over the placer's marker tasks.
        const IkTaskBinding binding = bindIkTrial(model, pose, ik);
        KinematicsData kin(model);
        calcPositionKinematics(model, kin, result.staticPose, false);
        double sum = 0;
        int n = 0;
        for (std::size_t t = 0; t < binding.markerTasks.size(); ++t) {
            const Eigen::Vector3d x = pose.xyz.row(0).segment<3>(3 * binding.sourceMarker[t]).transpose();
            if (!x.allFinite()) continue;
            const double e = (calcMarkerLocation(model, kin, binding.markerTasks[t].marker) - x).norm();
            sum += e * e;
            ++n;
            if (e > result.placementMax) {
                result.placementMax = e;
                result.placementWorstMarker = model.markers[static_cast<std::size_t>(binding.markerTasks[t].marker)].name;
            }
        }
        result.placementRms = n > 0 ? std::sqrt(sum / n) : 0;
    }

    KinematicsData k(model);
    calcPositionKinematics(model, k, result.staticPose, false);
    const xml::Source& src = md.getSource();
    forEachChild(md.updSetObjects("MarkerSet", false), [&](XMLElement* m) {
        if (xml::boolean(src, m->FirstChildElement("fixed"), false)) return;
        const int tm = trial.findMarker(xml::name(m));
        const int mm = model.findMarker(xml::name(m));
        if (tm < 0 || mm < 0) return;
        const Eigen::Vector3d x = visibleMean.segment<3>(3 * tm);
        if (!x.allFinite()) {
            result.warnings.push_back("marker '" + xml::name(m) + "' has no valid position in " + trialFile + ": not moved");
            return;
        }
        if (const auto* f = m->FirstChildElement("socket_parent_frame");
            f && xml::lastPathComponent(xml::text(f)) != model.bodies[static_cast<std::size_t>(model.markers[mm].body)].name)
            throw xml::errorAt(src, m, "marker '" + xml::name(m) + "' is attached to the offset frame '" + xml::text(f) +
                                           "'; placing markers on offset frames is not supported");
        setVec3(m->FirstChildElement("location"), k.X_GB[static_cast<std::size_t>(model.markers[mm].body)].inverse() * x);
        ++result.markersMoved;
    });
    result.markersPlaced = true;

    result.staticPoseMotion = makeCoordinatesTable(model, pose.time, q);
    result.staticPoseMotion.title = "static pose";
}

}  // namespace

ScaleToolResult runScaleTool(const ScaleSetup& setup, const ScaleToolOptions& options) {
    ScaleToolResult result;
    // 1. GenericModelMaker
    const std::string modelFile = findToolModelFile(setup.setupFile, setup.modelFile, options.modelFile);
    result.inputs = {setup.setupFile, modelFile, setup.markerSetFile,
                     options.staticTrialFile.empty() ? setup.scalerMarkerFile : options.staticTrialFile,
                     options.staticTrialFile.empty() ? setup.placerMarkerFile : options.staticTrialFile, setup.placerCoordinateFile};
    OsimDocument md(modelFile);
    if (!setup.markerSetFile.empty()) md.mergeMarkerSet(readMarkerSetFile(setup.markerSetFile));
    if (!setup.toolName.empty()) md.updModel()->SetAttribute("name", setup.toolName.c_str());
    const Model generic = md.load();
    for (std::size_t b = 1; b < generic.bodies.size(); ++b) result.genericMass += generic.bodies[b].mass;

    // 2. ModelScaler
    std::vector<SegmentScale> scales;
    scales.push_back({"ground", Eigen::Vector3d::Ones(), true});
    for (std::size_t b = 1; b < generic.bodies.size(); ++b) scales.push_back({generic.bodies[b].name, Eigen::Vector3d::Ones(), true});
    auto findScale = [&](const std::string& segment) -> SegmentScale* {
        for (auto& s : scales)
            if (s.segment == segment) return &s;
        return nullptr;
    };
    Model scaled = generic;
    if (setup.scalerApply) {
        KinematicsData pose(generic);
        calcPositionKinematics(generic, pose, getAssembledDefaultQ(generic), false);
        for (const auto& step : setup.scalingOrder) {
            if (step == "measurements") {
                const std::string trialFile = options.staticTrialFile.empty() ? setup.scalerMarkerFile : options.staticTrialFile;
                if (trialFile.empty()) throw makeError(setup.setupFile, 0, "measurements are used but <ModelScaler> names no <marker_file>");
                if (setup.scalerTimeRange.first < 0 && setup.scalerTimeRange.second < 0)
                    throw makeError(setup.setupFile, 0, "measurements are used but <ModelScaler> has no <time_range>");
                const MarkerTrajectories trial = readTrc(trialFile);
                if (trial.getNumFrames() == 0) throw makeError(trialFile, 0, "the static trial has no frames");
                refuseRangeOutsideTrial(setup.setupFile, "ModelScaler", setup.scalerTimeRange, trial);
                const auto frames = findFrameRange(trial.time, setup.scalerTimeRange.first, setup.scalerTimeRange.second);
                for (const auto& spec : setup.measurements) {
                    if (!spec.apply) continue;
                    MeasurementResult m = takeMeasurement(spec, generic, pose, trial, frames);
                    if (m.used) {
                        for (const auto& [body, axes] : spec.bodyAxes) {
                            SegmentScale* s = findScale(body);
                            if (!s) {
                                result.warnings.push_back("measurement '" + spec.name + "' names body '" + body + "', which the model does not have");
                                continue;
                            }
                            for (const auto& a : text::splitWhitespace(axes)) s->factors[std::toupper(a[0]) - 'X'] = m.factor;
                        }
                    } else {
                        result.warnings.push_back("measurement '" + spec.name + "' not used: " + m.whyNotUsed);
                    }
                    result.measurements.push_back(m);
                }
            } else {
                for (const auto& manual : setup.manualScales) {
                    if (!manual.apply) continue;
                    if (SegmentScale* s = findScale(manual.segment)) s->factors = manual.factors;
                    else result.warnings.push_back("manual scale for '" + manual.segment + "': the model has no such body");
                }
            }
        }
        FactorMap factors;
        for (const auto& s : scales) factors[s.segment] = s.factors;
        std::vector<BodyInertial> inertials;
        scaleDocument(md, factors, setup.preserveMassDistribution, setup.mass, inertials, result.warnings);
        const Model afterGeometry = md.load();
        result.musclesRescaled = rescalePathLengths(md, generic, afterGeometry, result);
        scaled = md.load();
        for (const auto& f : md.getOffsetFrameNames()) scales.push_back({f, Eigen::Vector3d::Ones(), true});
        result.appliedScales = scales;
        result.scaledModel = md.print();
    }
    for (std::size_t b = 1; b < scaled.bodies.size(); ++b) result.scaledMass += scaled.bodies[b].mass;

    // 3. MarkerPlacer
    if (setup.placerApply) {
        placeMarkers(setup, options, md, result);
        result.placedModel = md.print();
        result.markerSet = md.printMarkerSet();
    }
    return result;
}

std::vector<std::string> writeScaleOutputs(const ScaleToolResult& r, const ScaleSetup& setup, const ScaleToolOptions& options) {
    const struct {
        std::string path;
        bool made;
    } outputs[] = {{outputPath(options, setup.scaledModelFile), !r.scaledModel.empty()},
                   {outputPath(options, setup.scaleSetFile), !r.appliedScales.empty()},
                   {outputPath(options, setup.placedModelFile), !r.placedModel.empty()},
                   {outputPath(options, setup.placedMotionFile), r.staticPoseMotion.time.size() > 0},
                   {outputPath(options, setup.placedMarkerFile), !r.markerSet.empty()}};
    std::vector<std::string> paths;
    for (const auto& o : outputs)
        if (o.made && !o.path.empty()) paths.push_back(o.path);
    refuseOutputsOverInputs(paths, r.inputs);
    std::vector<std::string> written;
    const auto wanted = [&](std::size_t k) { return outputs[k].made && !outputs[k].path.empty() ? (written.push_back(outputs[k].path), true) : false; };
    if (wanted(0)) writeTextFile(outputs[0].path, r.scaledModel);
    if (wanted(1)) {
        if (const fs::path dir = fs::path(outputs[1].path).parent_path(); !dir.empty()) fs::create_directories(dir);
        writeScaleSet(outputs[1].path, r.appliedScales);
    }
    if (wanted(2)) writeTextFile(outputs[2].path, r.placedModel);
    if (wanted(3)) writeToolTable(outputs[3].path, r.staticPoseMotion);
    if (wanted(4)) writeTextFile(outputs[4].path, r.markerSet);
    return written;
}

}  // namespace rtmsk
