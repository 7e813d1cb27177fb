#include "reference/simbody_system.hpp"

#include "common/error.hpp"

namespace rtmsk {

namespace {

SimTK::Vec3 toVec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

SimTK::Transform toTransform(const Transform& X) {
    SimTK::Mat33 R;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) R(i, j) = X.R(i, j);
    return SimTK::Transform(SimTK::Rotation(R, true), toVec3(X.p));
}

// A model function as a Simbody Function of zero or one argument.
class AxisFunction : public SimTK::Function {
public:
    AxisFunction(ScalarFunction fn, int arguments) : fn_(std::move(fn)), arguments_(arguments) {}
    double calcValue(const SimTK::Vector& x) const override { return fn_.calcValue(arguments_ ? x[0] : 0.0); }
    double calcDerivative(const SimTK::Array_<int>& order, const SimTK::Vector& x) const override {
        const FunctionValue v = fn_.calc(arguments_ ? x[0] : 0.0);
        if (order.size() == 1) return v.df;
        if (order.size() == 2) return v.ddf;
        return 0.0;
    }
    int getArgumentSize() const override { return arguments_; }
    int getMaxDerivativeOrder() const override { return 2; }

private:
    ScalarFunction fn_;
    int arguments_;
};

// f(q_ind) - q_dep, the constraint function of a coordinate coupler.
class CouplerFunction : public SimTK::Function {
public:
    explicit CouplerFunction(ScalarFunction fn) : fn_(std::move(fn)) {}
    double calcValue(const SimTK::Vector& x) const override { return fn_.calcValue(x[0]) - x[1]; }
    double calcDerivative(const SimTK::Array_<int>& order, const SimTK::Vector& x) const override {
        const FunctionValue v = fn_.calc(x[0]);
        if (order.size() == 1) return order[0] == 0 ? v.df : -1.0;
        if (order.size() == 2) return order[0] == 0 && order[1] == 0 ? v.ddf : 0.0;
        return 0.0;
    }
    int getArgumentSize() const override { return 2; }
    int getMaxDerivativeOrder() const override { return 2; }

private:
    ScalarFunction fn_;
};

}  // namespace

// The caller's forces, added to whatever else acts (gravity).
struct SimbodySystem::AppliedForces : SimTK::Force::Custom::Implementation {
    SimTK::Vector_<SimTK::SpatialVec> body;
    SimTK::Vector mobility;
    void calcForce(const SimTK::State&, SimTK::Vector_<SimTK::SpatialVec>& bodyForces, SimTK::Vector_<SimTK::Vec3>&,
                   SimTK::Vector& mobilityForces) const override {
        if (body.size() == bodyForces.size()) bodyForces += body;
        if (mobility.size() == mobilityForces.size()) mobilityForces += mobility;
    }
    SimTK::Real calcPotentialEnergy(const SimTK::State&) const override { return 0; }
};

SimTK::Vector_<SimTK::SpatialVec>& SimbodySystem::updAppliedBodyForces() { return applied_->body; }
SimTK::Vector& SimbodySystem::updAppliedMobilityForces() { return applied_->mobility; }

SimbodySystem::SimbodySystem(const Model& model)
    : model_(model), matter_(system_), forces_(system_), mobodOfBody_(model.bodies.size()),
      coordinateMobod_(model.getNumCoordinates()), coordinateQ_(model.getNumCoordinates()) {
    SimTK::Force::UniformGravity(forces_, matter_, toVec3(model.gravity));
    applied_ = new AppliedForces;
    SimTK::Force::Custom(forces_, applied_);
    mobodOfBody_[0] = SimTK::GroundIndex;
    for (int j : model.jointOrder) {
        const Joint& joint = model.joints[j];
        const Body& b = model.bodies[joint.childBody];
        SimTK::Mat33 I;
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) I(r, c) = b.inertia(r, c);
        const SimTK::Inertia central(SimTK::SymMat33(I(0, 0), I(1, 0), I(1, 1), I(2, 0), I(2, 1), I(2, 2)));
        const SimTK::Vec3 com = toVec3(b.massCenter);
        SimTK::Body::Rigid body(SimTK::MassProperties(b.mass, com, central.shiftFromMassCenter(-com, b.mass)));
        SimTK::MobilizedBody& parent = matter_.updMobilizedBody(mobodOfBody_[joint.parentBody]);
        const SimTK::Transform X_PF = toTransform(joint.X_PF), X_BM = toTransform(joint.X_BM);
        const int nq = static_cast<int>(joint.coordinates.size());
        auto localIndex = [&](int coordinate) {
            for (int k = 0; k < nq; ++k)
                if (joint.coordinates[k] == coordinate) return k;
            return -1;
        };
        SimTK::MobilizedBodyIndex index;
        if (nq == 0) {
            index = SimTK::MobilizedBody::Weld(parent, X_PF, body, X_BM).getMobilizedBodyIndex();
        } else if (joint.type == JointType::Custom) {
            std::vector<const SimTK::Function*> functions;
            std::vector<std::vector<int>> coordIndices;
            std::vector<SimTK::Vec3> axes;
            for (const TransformAxis& a : joint.axes) {
                const int arg = a.coordinate >= 0 ? 1 : 0;
                functions.push_back(new AxisFunction(a.function, arg));
                coordIndices.push_back(arg ? std::vector<int>{localIndex(a.coordinate)} : std::vector<int>{});
                axes.push_back(toVec3(a.axis));
            }
            index = SimTK::MobilizedBody::FunctionBased(parent, X_PF, body, X_BM, nq, functions, coordIndices, axes)
                        .getMobilizedBodyIndex();
        } else {
            switch (joint.type) {
                case JointType::Pin: index = SimTK::MobilizedBody::Pin(parent, X_PF, body, X_BM).getMobilizedBodyIndex(); break;
                case JointType::Slider: index = SimTK::MobilizedBody::Slider(parent, X_PF, body, X_BM).getMobilizedBodyIndex(); break;
                case JointType::Universal: index = SimTK::MobilizedBody::Universal(parent, X_PF, body, X_BM).getMobilizedBodyIndex(); break;
                case JointType::Gimbal: index = SimTK::MobilizedBody::Gimbal(parent, X_PF, body, X_BM).getMobilizedBodyIndex(); break;
                case JointType::Ball: index = SimTK::MobilizedBody::Ball(parent, X_PF, body, X_BM).getMobilizedBodyIndex(); break;
                case JointType::Free: index = SimTK::MobilizedBody::Free(parent, X_PF, body, X_BM).getMobilizedBodyIndex(); break;
                case JointType::Planar: index = SimTK::MobilizedBody::Planar(parent, X_PF, body, X_BM).getMobilizedBodyIndex(); break;
                default: throw Error(std::string("joint type ") + toString(joint.type) + " cannot be built in Simbody");
            }
        }
        mobodOfBody_[joint.childBody] = index;
        for (int k = 0; k < nq; ++k) {
            coordinateMobod_[joint.coordinates[k]] = index;
            coordinateQ_[joint.coordinates[k]] = SimTK::MobilizerQIndex(k);
        }
    }
    for (const CoordinateCoupler& c : model.couplers) {
        SimTK::Array_<SimTK::MobilizedBodyIndex> mobods{coordinateMobod_[c.independent], coordinateMobod_[c.dependent]};
        SimTK::Array_<SimTK::MobilizerQIndex> qs{coordinateQ_[c.independent], coordinateQ_[c.dependent]};
        SimTK::Constraint::CoordinateCoupler(matter_, new CouplerFunction(c.function), mobods, qs);
    }
    state_ = system_.realizeTopology();
    applied_->body.resize(matter_.getNumBodies());
    applied_->body.setToZero();
    applied_->mobility.resize(state_.getNU());
    applied_->mobility.setToZero();
    // Ball and Free joints carry OpenSim's Euler-angle coordinates, not quaternions.
    matter_.setUseEulerAngles(state_, true);
    system_.realizeModel(state_);
    setQ(state_, model.getDefaultQ());
}

void SimbodySystem::setQ(SimTK::State& state, const Eigen::VectorXd& q) const {
    for (int c = 0; c < model_.getNumCoordinates(); ++c)
        matter_.getMobilizedBody(coordinateMobod_[c]).setOneQ(state, coordinateQ_[c], q[c]);
}

void SimbodySystem::restrictAssembler(SimTK::Assembler& assembler) const {
    for (int c = 0; c < model_.getNumCoordinates(); ++c) {
        const auto& co = model_.coordinates[static_cast<std::size_t>(c)];
        if (co.locked) assembler.lockQ(getCoordinateMobilizer(c), getCoordinateQIndex(c));
        else if (co.clamped) assembler.restrictQ(getCoordinateMobilizer(c), getCoordinateQIndex(c), co.rangeMin, co.rangeMax);
    }
}

Eigen::VectorXd SimbodySystem::getQ(const SimTK::State& state) const {
    Eigen::VectorXd q(model_.getNumCoordinates());
    for (int c = 0; c < model_.getNumCoordinates(); ++c) q[c] = matter_.getMobilizedBody(coordinateMobod_[c]).getOneQ(state, coordinateQ_[c]);
    return q;
}

}  // namespace rtmsk
