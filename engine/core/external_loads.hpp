#pragma once
// External loads: OpenSim's ExternalLoads XML (ExternalForce entries) bound to
// the GRF table it names, and raw force-plate loads (force and moment about
// the plate origin, no centre of pressure) for the real-time path.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "model.hpp"
#include "natural_spline.hpp"
#include "table_io.hpp"

namespace rtmsk {

struct ExternalForceSpec {
    std::string name;
    std::string appliedToBody;
    std::string forceExpressedInBody = "ground";
    std::string pointExpressedInBody = "ground";
    std::string forceIdentifier, pointIdentifier, torqueIdentifier;
    int line = 0;  // in the XML, for messages
};

struct ExternalLoadsSpec {
    std::string file;
    std::string dataFile;  // resolved against the XML's folder
    std::vector<ExternalForceSpec> forces;
};

ExternalLoadsSpec readExternalLoads(const std::string& path);

// One load on one body at one instant. Vectors are given in the frames named
// by the body indices (0 = ground); the ID solver expresses them in ground.
struct AppliedLoad {
    int body = -1;
    int forceFrame = 0, pointFrame = 0;
    Eigen::Vector3d force = Eigen::Vector3d::Zero();
    bool hasPoint = false;               // else the force acts at the body origin
    Eigen::Vector3d point = Eigen::Vector3d::Zero();
    Eigen::Vector3d torque = Eigen::Vector3d::Zero();
};

// A force plate's raw output: force and moment about the plate origin, both
// in ground. Applying F at the origin plus that moment is mechanically the
// same as F at the centre of pressure plus the free torque, without ever
// forming the (noisy, undefined at low load) centre of pressure.
AppliedLoad makePlateLoad(int body, const Eigen::Vector3d& plateOriginG, const Eigen::Vector3d& forceG,
                          const Eigen::Vector3d& momentAboutOriginG);

// Centre of pressure of a horizontal plate (normal +y, surface through the
// plate origin) from its force and its moment about the origin, all in ground.
// Below `minVerticalForce` (N) the COP is undefined (at heel strike and toe-off
// it shoots off to infinity): it then holds the last valid value, or the plate
// origin before any, the free torque is zero and `valid` is false.
struct CenterOfPressure {
    Eigen::Vector3d point = Eigen::Vector3d::Zero();
    double freeTorque = 0;  // about the vertical, N m
    bool valid = false;
};
CenterOfPressure calcCenterOfPressure(const Eigen::Vector3d& plateOriginG, const Eigen::Vector3d& forceG,
                                      const Eigen::Vector3d& momentAboutOriginG, double minVerticalForce,
                                      const CenterOfPressure& previous);

// ExternalLoads bound to a model and its data: each column is interpolated
// with a natural cubic spline in time, as OpenSim's ExternalForce does
// (GCVSpline of degree 3 at zero error variance).
class ExternalLoads {
public:
    // With model == nullptr the bodies are left unresolved (-1): a driver that
    // only replays the loads needs no model.
    ExternalLoads(const Model* model, const ExternalLoadsSpec& spec, const Table& data);
    int getNumLoads() const { return static_cast<int>(bindings_.size()); }
    double getFirstTime() const { return firstTime_; }
    double getLastTime() const { return lastTime_; }
    // Fills loads (resized once to getNumLoads()).
    void calcLoads(double t, std::vector<AppliedLoad>& loads) const;

private:
    struct Binding {
        AppliedLoad prototype;
        int forceColumn = -1, pointColumn = -1, torqueColumn = -1;  // first of 3 spline columns, or -1
    };
    std::vector<Binding> bindings_;
    std::unique_ptr<NaturalSpline> spline_;
    double firstTime_ = 0, lastTime_ = 0;
};

}  // namespace rtmsk
