// Placeholder until this command lands.
#include <stdexcept>

#include "commands.hpp"

namespace drivepop::app {
void add_sweep(CLI::App& root) {
  auto* sub = root.add_subcommand("sweep", "(not yet available)");
  sub->callback([] { throw std::runtime_error("drivepop sweep is not implemented yet"); });
}
}  // namespace drivepop::app
