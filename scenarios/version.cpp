#include <swarm/scenario/version.hpp>

#include "swarm_version_info.hpp"  // generated at build time (cmake/version.cmake)

namespace swarm::scenario {

std::string swarmfieldVersion() { return SWARM_VERSION; }
std::string swarmfieldGitCommit() { return SWARM_GIT_COMMIT; }
std::string versionLine(const std::string& program) {
  return program + " (swarmfield " + swarmfieldVersion() + ", git " + swarmfieldGitCommit() + ")";
}

}  // namespace swarm::scenario
