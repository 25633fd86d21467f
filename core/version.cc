#include "core/version.h"

// BINPICK_VERSION is defined for this file only (core/CMakeLists.txt), from project(VERSION).
#ifndef BINPICK_VERSION
#error "BINPICK_VERSION must be defined by the build"
#endif

namespace binpick::core {

const char* Version() { return BINPICK_VERSION; }

const char* VersionString() { return "binpick " BINPICK_VERSION; }

}  // namespace binpick::core
