#pragma once
// C3D files (c3d.org): 3D marker trajectories, analog channels and force
// platforms, read without any third-party C3D library.
//
// What is read follows the C3D User Guide and matches what OpenSim's
// C3DFileAdapter (through ezc3d) reports, so its CI-verified references
// (std_walking*_markers.trc, std_walking*_grfs.sto, std_cop_walking*_grfs.sto)
// are our acceptance test:
//   - Intel, DEC and MIPS processor formats; integer (scaled) or float data.
//   - A marker whose residual is negative, or that sits exactly at (0,0,0),
//     is missing (NaN).
//   - Analog value = (raw - ANALOG:OFFSET) * ANALOG:SCALE * ANALOG:GEN_SCALE.
//   - Force platforms of TYPE 2 and 4 (six channels; type 4 applies
//     CAL_MATRIX) and 3 (Kistler, eight channels). Forces and moments are
//     the channels' values turned into the lab frame, as ezc3d and OpenSim
//     give them: the ground's reaction on the subject (a plate's z points
//     into the floor and its channels read the reaction, so the lab's up
//     component is positive in stance: +715 N in walking2.c3d). The moment
//     is about the centre of the plate's surface (the mean of its four
//     CORNERS), so it does not depend on where the transducer sits.
// Everything stays in the file's units (POINT:UNITS, usually mm); callers
// convert with `getPointUnitsToMetres()`.
#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace rtmsk {

struct C3dForcePlate {
    int type = 0;
    std::array<int, 8> channels{};  // 0-based analog channel indices (6 or 8 used)
    Eigen::Matrix3d plateToLab;     // columns: the plate's axes in the lab
    Eigen::Vector3d center;         // mean of the corners, lab frame, point units
    std::array<Eigen::Vector3d, 4> corners;  // FORCE_PLATFORM:CORNERS, lab frame, point units
    Eigen::Vector3d origin;         // transducer origin from the surface centre, plate frame
    Eigen::Matrix<double, 6, 6> calibration = Eigen::Matrix<double, 6, 6>::Identity();
    std::array<double, 12> copCorrection{};  // type 3: FPCOPPOLY coefficients
};

// One plate sample: what the plate measured, in the lab frame.
struct C3dPlateSample {
    Eigen::Vector3d force;             // N (FORCE_PLATFORM units)
    Eigen::Vector3d momentAtCenter;    // about the surface centre, force x point units
    Eigen::Vector3d centerOfPressure;  // lab frame, point units (NaN-free only when loaded)
    Eigen::Vector3d freeTorque;        // about the centre of pressure
};

struct C3dTrial {
    std::string sourceFile;
    double pointRate = 0;       // frames per second
    int analogPerFrame = 0;     // analog samples per marker frame
    int firstFrame = 1;         // as numbered in the file
    std::string pointUnits;     // POINT:UNITS
    std::vector<std::string> markerNames;
    Eigen::MatrixXd markers;    // frames x (3 * markers), point units, NaN where missing
    std::vector<std::string> analogLabels;
    Eigen::MatrixXd analog;     // (frames * analogPerFrame) x channels, scaled
    std::vector<C3dForcePlate> plates;

    int getNumFrames() const { return static_cast<int>(markers.rows()); }
    int getNumAnalogSamples() const { return static_cast<int>(analog.rows()); }
    double getAnalogRate() const { return pointRate * analogPerFrame; }
    // Times start at zero for the first stored frame, as OpenSim's adapter does.
    double getFrameTime(int frame) const { return frame / pointRate; }
    double getAnalogTime(int sample) const { return sample / getAnalogRate(); }
    double getPointUnitsToMetres() const;
};

C3dTrial readC3d(const std::string& path);

// The plate's wrench at one analog sample, computed as ezc3d does.
// `analogRow` is typically a row of C3dTrial::analog (column-major, so
// strided); the inner stride is accepted as is, so no temporary is made.
using AnalogRow = Eigen::Ref<const Eigen::RowVectorXd, 0, Eigen::InnerStride<>>;
C3dPlateSample calcPlateSample(const C3dForcePlate& plate, const AnalogRow& analogRow);

// Converts a DEC (VAX F-floating) value to IEEE; exposed for its unit test.
float decodeDecFloat(const unsigned char bytes[4]);

}  // namespace rtmsk
