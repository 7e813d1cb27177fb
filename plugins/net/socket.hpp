#pragma once
// The few socket operations live drivers and device simulators need, over
// IPv4: every wait is bounded (a stop never waits on the network), every
// failure is a message naming the address, and nothing allocates once a
// socket is open. Linux only (poll, SOCK_NONBLOCK).
#include <netinet/in.h>
#include <sys/types.h>
#include <poll.h>

#include <cstdint>
#include <string>

namespace rtmsk::net {

std::uint64_t monotonicNs();

// An owned file descriptor.
class Fd {
public:
    Fd() = default;
    explicit Fd(int fd) : fd_(fd) {}
    Fd(Fd&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
    Fd& operator=(Fd&& o) noexcept;
    Fd(const Fd&) = delete;
    Fd& operator=(const Fd&) = delete;
    ~Fd() { reset(); }
    int get() const { return fd_; }
    bool isOpen() const { return fd_ >= 0; }
    void reset();

private:
    int fd_ = -1;
};

struct Endpoint {
    sockaddr_in address{};
    std::string text;  // "host:port", for messages
};

// Resolves a host name or dotted address; throws std::invalid_argument naming it.
Endpoint resolve(const std::string& host, std::uint16_t port);
bool isMulticast(const Endpoint& e);

// [rt] A datagram (recvfrom) and the host it came from; n as recv's.
struct Datagram {
    ssize_t bytes = -1;
    in_addr from{};
};
Datagram receiveFrom(int fd, std::uint8_t* buffer, std::size_t size, int flags);
// Dotted text of an address, for messages.
std::string formatAddress(const in_addr& a);

// A TCP connection within timeoutNs, TCP_NODELAY set (a real-time stream of
// small packets must not wait for Nagle). On failure: closed, and `error`
// says why ("connection refused", "timed out").
Fd connectTcp(const Endpoint& to, std::int64_t timeoutNs, std::string& error);
// TCP_NODELAY on an accepted connection: a server streaming frames must not
// wait for the client's delayed ACK (40 ms on Linux).
void setNoDelay(int fd);
// A listening TCP socket; port 0 picks a free one (see getLocalPort).
Fd listenTcp(const Endpoint& at);
// A UDP socket bound to `at` (port 0: any). A multicast `group` is joined on
// the interface whose address is `interfaceAddress` (empty: any).
Fd openUdp(const Endpoint& at, const std::string& group = {}, const std::string& interfaceAddress = {});
std::uint16_t getLocalPort(int fd);

// >0 ready, 0 timed out, <0 error or hang-up (errno set).
int waitReadable(int fd, std::int64_t timeoutNs);
// poll(2) with a nanosecond timeout (ppoll), EINTR retried: what poll returns.
int pollFds(pollfd* fds, std::size_t count, std::int64_t timeoutNs);
// Sends all bytes within timeoutNs; false on error, timeout or a closed peer.
bool sendAll(int fd, const void* data, std::size_t size, std::int64_t timeoutNs);

}  // namespace rtmsk::net
