// The version of every a3p program (CMake's project version): printed by --version, and in
// a3pd's a3p_build_info metric.
#pragma once

namespace a3p {

#ifdef A3P_VERSION
inline constexpr const char* kVersion = A3P_VERSION;
#else
inline constexpr const char* kVersion = "unknown";
#endif

#if defined(__clang__)
inline constexpr const char* kCompiler = "clang " __clang_version__;
#elif defined(__GNUC__)
inline constexpr const char* kCompiler = "gcc " __VERSION__;
#else
inline constexpr const char* kCompiler = "unknown";
#endif

}  // namespace a3p
