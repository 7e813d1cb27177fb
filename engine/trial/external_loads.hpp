#pragma once
// ExternalLoads bound to their data: what OpenSim's ExternalForce computes
// at any time of a trial, for the offline tools and the replay drivers.
#include <memory>
#include <vector>

#include "io/table_io.hpp"
#include "multibody/loads.hpp"
#include "multibody/model.hpp"
#include "parsers/setup/external_loads_setup.hpp"
#include "signal/natural_spline.hpp"

namespace rtmsk {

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
