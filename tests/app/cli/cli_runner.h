#pragma once
// Runs the binpick executable as a user would: its exit code, stdout and stderr.
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

namespace binpick::testing {

struct CliRun {
  int code = -1;
  std::string out;
  std::string err;
};

inline CliRun Binpick(const std::string& args) {
  const std::filesystem::path err_file =
      std::filesystem::temp_directory_path() / ("binpick_cli_err_" + std::to_string(::getpid()));
  const std::string cmd = std::string(BINPICK_EXE) + " " + args + " 2>" + err_file.string();
  CliRun r;
  FILE* pipe = ::popen(cmd.c_str(), "r");
  EXPECT_NE(pipe, nullptr);
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), pipe) != nullptr) r.out += buf.data();
  const int status = ::pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(err_file);
  r.err.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  std::filesystem::remove(err_file);
  return r;
}

}  // namespace binpick::testing
