// Ctrl-C for long commands: SIGINT and SIGTERM set a flag instead of killing the process, and the
// work loops call throw_if_interrupted(), so the exception unwinds through the writers (which
// remove their .part files) and main() exits with 130 (SIGINT) or 143 (SIGTERM) — nothing
// half-written is left behind; a training keeps its checkpoint for --resume. A second signal while
// unwinding kills the process the default way. Installed by the commands whose loops poll (pose,
// transfer, sample, train, appearance dataset, batch): any other command keeps the default (it dies
// at once; its writers' .part files are never renamed into place).
//
//   install_interrupt_handler();               // at the start of a polling command
//   for (...) { throw_if_interrupted(); ... }  // Error(kInterrupted)
#pragma once

#include <string>

namespace reenact::pipeline {

void install_interrupt_handler();
bool interrupted();
void throw_if_interrupted();
// Error(kInterrupted or kTerminated, by the signal received) with `message`.
[[noreturn]] void throw_interrupted(const std::string& message);

}  // namespace reenact::pipeline
