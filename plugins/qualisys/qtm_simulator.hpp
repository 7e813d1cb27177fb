#pragma once
// A QTM real-time server for tests, demos and labs without the cameras: it
// serves a recorded C3D trial as QTM would stream a live measurement. The
// clock runs from run(): frame k is due k / rate seconds later, whether or
// not anyone listens, as a camera system would.
//
// Speaks the commands a streaming client needs (Version, QTMVersion,
// ByteOrder, GetParameters, GetCurrentFrame, StreamFrames over TCP or UDP,
// TakeControl, ReleaseControl); anything else gets QTM's "Parse Error".
// 3D is sent in mm in the C3D's lab frame; force plates in their own frame
// (axes from the corners, origin at the surface centre): force (N), moment
// about that centre (N m), centre of pressure (mm); Force carries the analog
// samples since the previous frame, ending at this frame's time, ForceSingle
// the last of them (the one taken with the markers, as C3D's nearest).
#include <poll.h>

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "io/c3d_io.hpp"
#include "plugins/qualisys/qtm_protocol.hpp"

namespace rtmsk::qtm {

struct SimulatorOptions {
    std::string host = "127.0.0.1";  // loopback unless a lab asks for more
    std::uint16_t port = kDefaultPort;  // 0: any free port (getPort())
    double rate = 0;                    // frames per second; 0: the trial's own
    bool loop = true;                   // false: NoMoreData after the last frame
};

class Simulator {
public:
    Simulator(const C3dTrial& trial, const SimulatorOptions& options);
    ~Simulator();
    std::uint16_t getPort() const { return port_; }
    const Parameters& getParameters() const { return params_; }
    // Serves until `stop` is set. Allocation happens here, never in clients.
    void run(const std::atomic<bool>& stop);
    // The values frame k carries (tests compare decoders against them).
    void calcFrame(std::uint64_t k, std::vector<float>& xyz, std::vector<float>& forces) const;
    std::uint32_t getSamplesPerFrame() const { return samplesPerFrame_; }
    std::uint64_t getFramesServed() const { return served_.load(); }

private:
    struct Client;
    void accept();
    bool handle(Client& c);  // false: close it
    void reply(Client& c, PacketType type, const std::string& text);
    // Frame k as the client asked for it; false when the client is gone.
    bool send(Client& c, std::uint64_t k);

    const C3dTrial& trial_;
    SimulatorOptions options_;
    Parameters params_;
    double rate_ = 0, toMillimetres_ = 1;
    std::uint32_t samplesPerFrame_ = 0;
    std::uint16_t port_ = 0;
    int listenFd_ = -1, udpFd_ = -1;
    std::vector<Client*> clients_;
    std::vector<pollfd> fds_;
    std::vector<std::uint8_t> out_;
    std::vector<float> xyz_, forces_, residuals_;
    std::atomic<std::uint64_t> served_{0};
    std::uint64_t current_ = 0;
};

}  // namespace rtmsk::qtm
