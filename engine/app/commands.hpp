#pragma once
// The one table of rtmsk's commands: each command's name, one-line summary,
// usage, description, options and function. `rtmsk`, `rtmsk help`, every
// `rtmsk <command> --help`, the option parser and the man page rtmsk(1)
// (generated at build time by `rtmsk __man`) all come from it, so they
// cannot disagree.
#include <string>
#include <vector>

#include "cli.hpp"

namespace rtmsk::cli {

struct OptionSpec {
    const char* name;   // "--<name>"
    const char* value;  // what it takes, e.g. "<file.osim>"; nullptr: a switch
    const char* help;
    bool repeatable = false;  // given several times, every value is kept (Flags::getAll)
};

struct CommandSpec {
    const char* name;
    const char* summary;                // one line
    std::vector<const char*> synopsis;  // each a usage line, after "rtmsk "
    const char* description;            // paragraphs ('\n' between lines)
    std::vector<OptionSpec> options;
    int (*run)(const Flags&);
    int minOperands = 0, maxOperands = 0;  // words that are not options (a file, a subcommand, an instance)
    bool hidden = false;                   // not listed (rtmsk's own processes)
};

const std::vector<CommandSpec>& getCommands();
const CommandSpec* findCommand(const std::string& name);

// The command line after the command's name, checked against its options.
Flags parseFlags(const CommandSpec& command, int argc, char** argv);

std::string formatUsage();                          // `rtmsk` and `rtmsk help`
std::string formatHelp(const CommandSpec& command);  // `rtmsk <command> --help`
std::string formatManPage();                        // rtmsk(1), roff
// "rtmsk 0.3.0 (git 1234abc)"
std::string getVersionLine();

}  // namespace rtmsk::cli
