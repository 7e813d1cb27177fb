#pragma once
// One exception type for every user-facing failure. The message always says
// where: file, line and element, so a lab can fix its input without a debugger.
#include <stdexcept>
#include <string>

namespace rtmsk {

class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// "file:line: message", the format compilers use, so editors can jump to it.
inline Error makeError(const std::string& file, int line, const std::string& message) {
    if (line > 0) return Error(file + ":" + std::to_string(line) + ": " + message);
    return Error(file + ": " + message);
}

}  // namespace rtmsk
