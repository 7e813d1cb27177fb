#include "plugins/net/socket.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace rtmsk::net {

std::uint64_t monotonicNs() {
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(ts.tv_nsec);
}

Fd& Fd::operator=(Fd&& o) noexcept {
    if (this != &o) {
        reset();
        fd_ = o.fd_;
        o.fd_ = -1;
    }
    return *this;
}

void Fd::reset() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
}

Endpoint resolve(const std::string& host, std::uint16_t port) {
    Endpoint e;
    e.text = host + ":" + std::to_string(port);
    e.address.sin_family = AF_INET;
    e.address.sin_port = htons(port);
    if (host.empty() || host == "*" || host == "0.0.0.0") {
        e.address.sin_addr.s_addr = htonl(INADDR_ANY);
        return e;
    }
    if (inet_pton(AF_INET, host.c_str(), &e.address.sin_addr) == 1) return e;
    addrinfo hints{}, *found = nullptr;
    hints.ai_family = AF_INET;
    const int rc = getaddrinfo(host.c_str(), nullptr, &hints, &found);
    if (rc != 0 || !found) throw std::invalid_argument("cannot resolve host '" + host + "': " + gai_strerror(rc));
    e.address.sin_addr = reinterpret_cast<sockaddr_in*>(found->ai_addr)->sin_addr;
    freeaddrinfo(found);
    return e;
}

Datagram receiveFrom(int fd, std::uint8_t* buffer, std::size_t size, int flags) {
    Datagram d;
    sockaddr_in from{};
    socklen_t length = sizeof from;
    d.bytes = ::recvfrom(fd, buffer, size, flags, reinterpret_cast<sockaddr*>(&from), &length);
    d.from = from.sin_addr;
    return d;
}

std::string formatAddress(const in_addr& a) {
    char text[INET_ADDRSTRLEN] = {};
    inet_ntop(AF_INET, &a, text, sizeof text);
    return text;
}

bool isMulticast(const Endpoint& e) { return IN_MULTICAST(ntohl(e.address.sin_addr.s_addr)); }

// ppoll, not poll: poll's milliseconds would make a 10 ms frame clock up to 1 ms late.
int pollFds(pollfd* fds, std::size_t count, std::int64_t timeoutNs) {
    const std::int64_t ns = timeoutNs > 0 ? timeoutNs : 0;
    const timespec ts{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
    int rc;
    do rc = ::ppoll(fds, count, &ts, nullptr);
    while (rc < 0 && errno == EINTR);
    return rc;
}

namespace {
int pollOne(int fd, short events, std::int64_t timeoutNs) {
    pollfd p{fd, events, 0};
    const int rc = pollFds(&p, 1, timeoutNs);
    if (rc <= 0) return rc;
    if ((p.revents & events) == 0) return -1;  // only an error or hang-up
    return rc;
}
}  // namespace

void setNoDelay(int fd) {
    const int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
}

Fd connectTcp(const Endpoint& to, std::int64_t timeoutNs, std::string& error) {
    Fd fd(::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
    if (!fd.isOpen()) {
        error = std::strerror(errno);
        return {};
    }
    setNoDelay(fd.get());
    if (::connect(fd.get(), reinterpret_cast<const sockaddr*>(&to.address), sizeof to.address) != 0) {
        if (errno != EINPROGRESS) {
            error = std::strerror(errno);
            return {};
        }
        if (pollOne(fd.get(), POLLOUT, timeoutNs) == 0) {
            error = "timed out";
            return {};
        }
        int soError = 0;
        socklen_t len = sizeof soError;
        getsockopt(fd.get(), SOL_SOCKET, SO_ERROR, &soError, &len);
        if (soError != 0) {
            error = std::strerror(soError);
            return {};
        }
    }
    return fd;
}

Fd listenTcp(const Endpoint& at) {
    Fd fd(::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
    if (!fd.isOpen()) throw std::runtime_error("socket: " + std::string(std::strerror(errno)));
    const int one = 1;
    setsockopt(fd.get(), SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (::bind(fd.get(), reinterpret_cast<const sockaddr*>(&at.address), sizeof at.address) != 0 || ::listen(fd.get(), 4) != 0)
        throw std::runtime_error("cannot listen on " + at.text + ": " + std::strerror(errno));
    return fd;
}

Fd openUdp(const Endpoint& at, const std::string& group, const std::string& interfaceAddress) {
    Fd fd(::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
    if (!fd.isOpen()) throw std::runtime_error("socket: " + std::string(std::strerror(errno)));
    const int one = 1;
    // Several programs (Motive's own clients, rtmsk probe) may share a multicast port.
    setsockopt(fd.get(), SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    const int buffer = 4 << 20;  // a burst of frames while the reader is descheduled must not overflow
    setsockopt(fd.get(), SOL_SOCKET, SO_RCVBUF, &buffer, sizeof buffer);
    if (::bind(fd.get(), reinterpret_cast<const sockaddr*>(&at.address), sizeof at.address) != 0)
        throw std::runtime_error("cannot bind UDP " + at.text + ": " + std::strerror(errno));
    if (!group.empty()) {
        ip_mreq request{};
        if (inet_pton(AF_INET, group.c_str(), &request.imr_multiaddr) != 1)
            throw std::invalid_argument("multicast group '" + group + "' is not an IPv4 address");
        request.imr_interface.s_addr = htonl(INADDR_ANY);
        if (!interfaceAddress.empty() && inet_pton(AF_INET, interfaceAddress.c_str(), &request.imr_interface) != 1)
            throw std::invalid_argument("interface address '" + interfaceAddress + "' is not an IPv4 address");
        if (setsockopt(fd.get(), IPPROTO_IP, IP_ADD_MEMBERSHIP, &request, sizeof request) != 0)
            throw std::runtime_error("cannot join multicast group " + group + ": " + std::strerror(errno));
    }
    return fd;
}

std::uint16_t getLocalPort(int fd) {
    sockaddr_in a{};
    socklen_t len = sizeof a;
    getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    return ntohs(a.sin_port);
}

int waitReadable(int fd, std::int64_t timeoutNs) { return pollOne(fd, POLLIN, timeoutNs); }

bool sendAll(int fd, const void* data, std::size_t size, std::int64_t timeoutNs) {
    const auto* p = static_cast<const unsigned char*>(data);
    const std::uint64_t deadline = monotonicNs() + static_cast<std::uint64_t>(timeoutNs > 0 ? timeoutNs : 0);
    while (size > 0) {
        const ssize_t n = ::send(fd, p, size, MSG_NOSIGNAL);
        if (n > 0) {
            p += n;
            size -= static_cast<std::size_t>(n);
            continue;
        }
        if (n < 0 && errno == EINTR) continue;
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
            const std::uint64_t now = monotonicNs();
            if (now >= deadline || pollOne(fd, POLLOUT, static_cast<std::int64_t>(deadline - now)) <= 0) return false;
            continue;
        }
        return false;
    }
    return true;
}

}  // namespace rtmsk::net
