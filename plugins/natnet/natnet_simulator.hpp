#pragma once
// A Motive (NatNet server) for tests, demos and labs without the cameras: it
// serves a recorded C3D trial as Motive streams a live take. Commands on UDP
// (Connect -> ServerInfo, RequestModelDef -> ModelDef, KeepAlive); frames go
// to every client that connected or sent a keep-alive (unicast), or to a
// multicast group. The layout is the one Motive's own traffic has
// (natnet_protocol.hpp): every C3D marker is a labelled marker of one rigid
// body "Subject" with a marker set of the same name, in metres in the C3D's
// lab frame; a missing marker is flagged occluded at (0,0,0). Each C3D force
// plate is a Motive force plate: described with its corners (metres, lab
// frame), its transducer origin and calibrated channels Fx..Mz, whose
// samples since the last frame (the analog ones, force and moment about the
// transducer in the plate's frame) come with each frame.
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "io/c3d_io.hpp"
#include "plugins/natnet/natnet_protocol.hpp"
#include "plugins/net/socket.hpp"

namespace rtmsk::natnet {

struct SimulatorOptions {
    std::string host = "127.0.0.1";
    std::uint16_t commandPort = kCommandPort;  // 0: any free port
    std::string multicastGroup;               // empty: unicast to the clients
    std::uint16_t dataPort = kDataPort;        // where multicast frames go
    double rate = 0;                           // 0: the trial's
    bool loop = true;
    std::string version = "3.0";
};

class Simulator {
public:
    Simulator(const C3dTrial& trial, const SimulatorOptions& options);
    std::uint16_t getCommandPort() const { return commandPort_; }
    std::uint16_t getDataPort() const { return options_.dataPort; }
    double getRate() const { return rate_; }
    const ModelDefs& getModelDefs() const { return defs_; }
    void run(const std::atomic<bool>& stop);
    // Frame k as it is sent.
    void makeFrame(std::uint64_t k, Frame& f) const;
    std::uint64_t getFramesServed() const { return served_.load(); }

private:
    const C3dTrial& trial_;
    SimulatorOptions options_;
    Version version_;
    ModelDefs defs_;
    ServerInfo info_;
    double rate_ = 0, toMetres_ = 1;
    std::uint16_t commandPort_ = 0;
    net::Fd command_, data_;
    std::atomic<std::uint64_t> served_{0};
};

}  // namespace rtmsk::natnet
