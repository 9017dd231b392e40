#pragma once
// Subcommand registry of the `chorus` binary. Each cmd_*.cpp registers itself with
// CHORUS_REGISTER_COMMAND; main() adds them all to the CLI11 app in name order.

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace chorus::app {

struct Command {
  std::string name;
  // Adds options to `sub`; returns the function to run after parsing (returns the exit code).
  std::function<std::function<int()>(CLI::App& sub)> setup;
  std::string description;
};

std::vector<Command>& Registry();

struct Registrar {
  Registrar(std::string name, std::string description,
            std::function<std::function<int()>(CLI::App&)> setup) {
    Registry().push_back({std::move(name), std::move(setup), std::move(description)});
  }
};

// Prints "chorus <cmd>: <reason>" to stderr and returns exit code 1.
int Fail(const std::string& command, const std::string& reason);

}  // namespace chorus::app

#define CHORUS_REGISTER_COMMAND(var, name, description, setup) \
  static ::chorus::app::Registrar var(name, description, setup)
