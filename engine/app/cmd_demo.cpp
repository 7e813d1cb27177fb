#include "cli.hpp"
#include "core/error.hpp"
namespace rtmsk::cli {
int runDemo(int, char**) { throw Error("demo: work in progress"); }
}
