// Placeholder until this command lands.
#include <stdexcept>

#include "commands.hpp"

namespace drivepop::app {
void add_reproduce(CLI::App& root) {
  auto* sub = root.add_subcommand("reproduce", "(not yet available)");
  sub->callback([] { throw std::runtime_error("drivepop reproduce is not implemented yet"); });
}
}  // namespace drivepop::app
