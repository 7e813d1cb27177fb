#pragma once
// Checks at the entry of a public algorithm, in Pinocchio's manner
// (PINOCCHIO_CHECK_ARGUMENT_SIZE): an argument of the wrong size is the
// caller's bug, which would otherwise read or write past an array. Every
// public calc* and solve* that takes vectors checks them first, and throws
// rtmsk::Error naming the function, the argument and both sizes. One
// comparison each, so the checks stay on in Release and on the real-time
// path: only a bug pays for the message.
#include <string>

#include "common/error.hpp"

namespace rtmsk {

[[noreturn, gnu::cold]] inline void throwSizeMismatch(const char* function, const char* argument, long long actual, long long expected) {
    throw Error(std::string(function) + ": " + argument + " has " + std::to_string(actual) + " entries where " + std::to_string(expected) +
                " are expected (it was made for another model or problem?)");
}

// function and argument: string literals ("calcInverseDynamics", "qdot").
template <class Actual, class Expected>
inline void checkSize(const char* function, const char* argument, Actual actual, Expected expected) {
    if (static_cast<long long>(actual) != static_cast<long long>(expected)) throwSizeMismatch(function, argument, static_cast<long long>(actual), static_cast<long long>(expected));
}

}  // namespace rtmsk
