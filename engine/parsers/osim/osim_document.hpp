#pragma once
// An OpenSim model file edited in its own XML document: the one place rtmsk
// writes .osim files (scaling, marker placement, IMU calibration). Whatever
// rtmsk does not model (geometry, muscles, controllers) comes through as it
// was, in the input's format version, so OpenSim reads the result as it
// read the input.
#include <tinyxml2.h>

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "multibody/model.hpp"
#include "parsers/osim/osim_loader.hpp"
#include "parsers/xml_util.hpp"

namespace rtmsk {

// A marker as a marker set file (or a model's MarkerSet) gives it.
struct MarkerSpec {
    std::string name, body;
    Eigen::Vector3d location = Eigen::Vector3d::Zero();
    bool fixed = false;
};
// The markers of a MarkerSet file (OpenSim's GenericModelMaker input).
std::vector<MarkerSpec> readMarkerSetFile(const std::string& path);

class OsimDocument {
public:
    // Refuses what it cannot edit faithfully: no <Model>, or the layout before
    // 20302 (sets inside <SimbodyEngine>), naming the file.
    explicit OsimDocument(const std::string& file);

    const xml::Source& getSource() const { return src_; }
    tinyxml2::XMLDocument& upd() { return doc_; }
    tinyxml2::XMLElement* updModel() { return model_; }
    // 4.x layout (a <JointSet>), else joints nested in bodies.
    bool isModern() const { return modern_; }

    // The document as the loader reads it now.
    Model load(LoadReport* report = nullptr) const;
    // The document as text, as it would be saved.
    std::string print() const;

    // The <objects> of the model's set <setName>, created (with the set) when asked.
    tinyxml2::XMLElement* updSetObjects(const char* setName, bool create);

    // The body a frame reference ends on: a body's name, "/bodyset/x",
    // "/ground", or a joint's offset frame ("/jointset/j/f", or "f" inside
    // joint j), followed through the offset frames' parents.
    std::string findBaseBody(const std::string& reference, const std::string& owningJoint = "") const;
    // The body of an element that names one (<body>) or a frame (<socket_parent_frame>).
    std::string findElementBody(const tinyxml2::XMLElement* el) const;
    // Offset frame names in the order OpenSim lists its physical frames.
    std::vector<std::string> getOffsetFrameNames();

    // OpenSim's Model::updateMarkerSet: a marker of the same name is replaced, a new one appended.
    void mergeMarkerSet(const std::vector<MarkerSpec>& markers);
    // The model's markers as a MarkerSet file of the document's version (its text).
    std::string printMarkerSet();

    // Each IMU's offset frame (in its body's <components>) and IMU component
    // (ComponentSet) added or updated, as OpenSim's IMUPlacer writes them.
    // 4.x files only (refused otherwise, naming the file).
    void addImus(const std::vector<Imu>& imus, const Model& model);

private:
    tinyxml2::XMLDocument doc_;
    xml::Source src_;
    tinyxml2::XMLElement* model_ = nullptr;
    bool modern_ = false;
    std::map<std::string, std::string> frames_;  // "joint/frame" -> its socket_parent
    void indexFrames();
};

}  // namespace rtmsk
