// The version every executable reports (--version) and every summary.json records.
#pragma once

#include <string>

namespace swarm::scenario {

std::string swarmfieldVersion();    // the project's, e.g. "0.1.0"
std::string swarmfieldGitCommit();  // `git describe --always --dirty` of the sources built, or "unknown"
// "transport (swarmfield 0.1.0, git 7e1ca29)", what --version prints.
std::string versionLine(const std::string& program);

}  // namespace swarm::scenario
