#include "pipeline/process/interrupt.h"

#include <atomic>
#include <csignal>

#include "io/core/error.h"

namespace reenact::pipeline {
namespace {

std::atomic<int> g_signal{0};

extern "C" void on_signal(int sig) {
  g_signal.store(sig);
  std::signal(sig, SIG_DFL);  // a second one ends the process at once
}

}  // namespace

void install_interrupt_handler() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}

bool interrupted() { return g_signal.load() != 0; }

void throw_interrupted(const std::string& message) {
  const bool term = g_signal.load() == SIGTERM;
  throw Error(term ? ErrorCode::kTerminated : ErrorCode::kInterrupted,
              std::string(term ? "terminated (SIGTERM)" : "interrupted (Ctrl-C)") + "; " + message);
}

void throw_if_interrupted() {
  if (interrupted()) throw_interrupted("no output was written");
}

}  // namespace reenact::pipeline
